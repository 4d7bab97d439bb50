"""The imperative shell: configuration, stages, executors and the `awh` command line."""
