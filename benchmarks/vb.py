"""Benchmark of online VB LDA: our `models.vb.OnlineLDA` against scikit-learn and gensim.

Run ``python -m benchmarks.vb [--docs N] [--codewords V] [--topics K] [--batch-sizes 16,256,1024]
[--repeats R] [--threads T]``. Every library makes one pass, in mini-batches, over the same
synthetic LDA corpus (fixed vocabulary, so all three can run) with the same K, batch size, priors
(α, η), learning-rate schedule (κ, τ0), E-step tolerance (1e-3) and cap (100 iterations); the
figures are the medians over R runs of documents and tokens per second, one pass each, from a
fresh model (the implementations take turns; "cpu s" is the process CPU time, steadier than wall
time on a shared machine). In float64 all three; in float32 ours (``e_step_dtype='float32'``)
and scikit-learn given float32 counts, which runs its E-step in float32: each is compared with
scikit-learn in the same precision. Ours also runs on CUDA when a GPU is available. The issue's
goal: at least 2x scikit-learn on CPU at batch sizes of 256 and more. Prints; asserts nothing.

scikit-learn (``partial_fit``, ``n_jobs=None``) and gensim (``LdaModel.update``) run their E-steps
on one core; torch gets ``--threads`` (default 1, the same footing).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
import torch

from models.vb import OnlineLDA, VBParams

ALPHA, ETA, KAPPA, TAU0 = 0.1, 0.01, 0.7, 10.0
SK64, SK32 = "sklearn partial_fit (float64)", "sklearn partial_fit (float32)"


def make_corpus(n_docs: int, n_codewords: int, n_topics: int, doc_length: int,
                seed: int = 0) -> sp.csr_matrix:
    """Documents drawn from LDA with sparse topics: counts of shape (n_docs, n_codewords)."""
    rng = np.random.default_rng(seed)
    beta = rng.dirichlet(np.full(n_codewords, 0.02), n_topics)
    theta = rng.dirichlet(np.full(n_topics, ALPHA), n_docs)
    lengths = rng.poisson(doc_length, n_docs).clip(min=1)
    counts = np.stack([rng.multinomial(n, t @ beta) for n, t in zip(lengths, theta, strict=True)])
    return sp.csr_matrix(counts.astype(np.float64))


def run_ours(X: sp.csr_matrix, n_topics: int, batch: int, device: str,
             e_step_dtype: str = "float64") -> Callable[[], None]:
    params = VBParams(alpha=ALPHA, eta=ETA, kappa=KAPPA, tau0=TAU0, batch_size=batch,
                      n_topics=n_topics, total_docs=X.shape[0], device=device,
                      e_step_dtype=e_step_dtype)
    vocabulary = np.arange(X.shape[1], dtype=np.int64)

    def run() -> None:
        model = OnlineLDA(dataclasses.replace(params, seed=int(time.time_ns() % 1000)))
        model.partial_fit(X, vocabulary)
        if device == "cuda":
            torch.cuda.synchronize()
    return run


def run_sklearn(X: sp.csr_matrix, n_topics: int, batch: int) -> Callable[[], None]:
    from sklearn.decomposition import LatentDirichletAllocation

    def run() -> None:
        LatentDirichletAllocation(
            n_components=n_topics, doc_topic_prior=ALPHA, topic_word_prior=ETA,
            learning_method="online", learning_decay=KAPPA, learning_offset=TAU0,
            batch_size=batch, total_samples=X.shape[0], mean_change_tol=1e-3,
            max_doc_update_iter=100).partial_fit(X)
    return run


def run_gensim(X: sp.csr_matrix, n_topics: int, batch: int) -> Callable[[], None] | None:
    try:
        from gensim.models import LdaModel
    except ImportError:
        return None
    bow = [list(zip(X.indices[X.indptr[d]:X.indptr[d + 1]].tolist(),
                    X.data[X.indptr[d]:X.indptr[d + 1]].tolist(), strict=True))
           for d in range(X.shape[0])]
    id2word = {i: str(i) for i in range(X.shape[1])}

    def run() -> None:
        model = LdaModel(num_topics=n_topics, id2word=id2word, chunksize=batch,
                         alpha=np.full(n_topics, ALPHA), eta=ETA, decay=KAPPA, offset=TAU0,
                         iterations=100, gamma_threshold=1e-3, eval_every=None,
                         dtype=np.float64)
        model.update(bow, chunksize=batch, update_every=1, eval_every=None)
    return run


def median_seconds(runs: dict[str, Callable[[], None]], repeats: int
                   ) -> dict[str, tuple[float, float]]:
    """Median wall and process-CPU seconds of each run; the runs take turns, so that a busy
    machine slows them alike."""
    wall: dict[str, list[float]] = {name: [] for name in runs}
    cpu: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            start, start_cpu = time.perf_counter(), time.process_time()
            run()
            wall[name].append(time.perf_counter() - start)
            cpu[name].append(time.process_time() - start_cpu)
    return {name: (statistics.median(wall[name]), statistics.median(cpu[name]))
            for name in runs}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--docs", type=int, default=2048)
    parser.add_argument("--codewords", type=int, default=3000)
    parser.add_argument("--topics", type=int, default=20)
    parser.add_argument("--doc-length", type=int, default=150)
    parser.add_argument("--batch-sizes", default="16,256,1024")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    X = make_corpus(args.docs, args.codewords, args.topics, args.doc_length)
    tokens = float(X.sum())
    print(f"online VB LDA: {X.shape[0]} docs, {X.shape[1]} codewords, {int(tokens)} tokens "
          f"({X.nnz} non-zeros), K={args.topics}, one pass; torch threads {args.threads}; "
          f"median of {args.repeats}")
    print(f"{'batch':>6} {'implementation':<33} {'wall s':>8} {'cpu s':>8} {'docs/s':>9} "
          f"{'tokens/s':>11} {'vs sklearn':>10}")
    X32 = X.astype(np.float32)
    for batch in (int(b) for b in args.batch_sizes.split(",")):
        # Each run with the scikit-learn run of its precision, which its ratio is to.
        runs: dict[str, tuple[Callable[[], None] | None, str]] = {
            "awh OnlineLDA (cpu, float64)": (run_ours(X, args.topics, batch, "cpu"), SK64),
            SK64: (run_sklearn(X, args.topics, batch), SK64),
            "gensim LdaModel.update (float64)": (run_gensim(X, args.topics, batch), SK64),
            "awh OnlineLDA (cpu, float32)": (run_ours(X, args.topics, batch, "cpu", "float32"),
                                             SK32),
            SK32: (run_sklearn(X32, args.topics, batch), SK32),
        }
        if torch.cuda.is_available():
            for dtype, reference in (("float64", SK64), ("float32", SK32)):
                runs[f"awh OnlineLDA (cuda, {dtype})"] = (
                    run_ours(X, args.topics, batch, "cuda", dtype), reference)
        seconds = median_seconds({name: run for name, (run, _) in runs.items()
                                  if run is not None}, args.repeats)
        for name, (run, reference) in runs.items():
            if run is None:
                print(f"{batch:>6} {name:<33} {'(not installed)':>8}")
                continue
            s, cpu = seconds[name]
            print(f"{batch:>6} {name:<33} {s:>8.3f} {cpu:>8.3f} {X.shape[0] / s:>9.0f} "
                  f"{tokens / s:>11.0f} {seconds[reference][0] / s:>9.2f}x")


if __name__ == "__main__":
    main()
