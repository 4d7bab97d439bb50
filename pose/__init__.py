"""2D pose refinement of depth-tracker skeletons from the robot's RGB frames (paper §3.2).

Pure functions over arrays (crops, heatmap and SimCC decoding, joint-set mapping,
back-projection) and the model files users bring (ONNX run with onnxruntime, TorchScript run
with torch), plus a small heatmap network and its training for the simulator's images. What
reads the lake and the logs is :mod:`pipeline.refine`'s.
"""
