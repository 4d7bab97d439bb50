"""How the E-step of online VB LDA lays out documents: token blocks and the working set.

`models.vb.estep` iterates the documents of a `TokenBlock` a `WorkingSet` at a time. Why this
layout (times from a 2-core x86 CPU, one thread, K = 20 topics, ~110 codewords per document):

- A document is a padded row of its distinct codewords (its slots). Its E-step needs
  exp(E log β) at every slot; gathered into a (slots x topics) matrix, both products of an
  iteration are then one batched row-vector x matrix product each (``torch.bmm``).
- Every tensor operation costs a few microseconds whatever its size (more right after the
  products, which push the interpreter's own data out of the cache), and an iteration is six of
  them, so an iteration should cover many documents. But the gathered matrices of a whole
  mini-batch (256 documents: 5 MB) do not stay in the core's cache between iterations, and
  streamed from memory the products run ~3x slower. The working set balances the two: ~60
  documents (1 MB; ~120 in float32) iterate together, and as they stop, queued documents take
  their rows.
- Which documents have stopped is read on the host, which costs a transfer (a sync on CUDA) and
  ~15 small operations: it is done every `CHECK_EVERY` iterations, from the γ those iterations
  left in the working set's history, so that each document still stops exactly where
  scikit-learn's per-document loop would stop it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import torch

from models.vb.numerics import shifted_exp

# Padded (docs x slots x topics) elements per block. A block's layout holds docs x slots codeword
# indices and counts (exp(E log β) is gathered for a working set at a time); on CPU a
# mini-batch of 1024 documents of ~150 codewords is one block (3e6 elements), and the cap only
# bounds the memory of `transform` on a large corpus.
BLOCK_ELEMENTS = {"cpu": 1 << 23, "cuda": 1 << 25}
# Bytes of a working set's exp(E log β) at its slots: 1 MB on CPU (see the module docstring),
# twice the documents in float32 as in float64; on CUDA, enough to fill the device.
WORKING_BYTES = {"cpu": 1 << 20, "cuda": 1 << 28}
# Iterations between looks at which documents have stopped: each look costs a host transfer and
# ~15 small operations; a document found stopped up to CHECK_EVERY - 1 iterations late costs
# nothing but its row's share of those iterations.
CHECK_EVERY = 8
# A working set is rebuilt when 1/_REBUILD_EVERY of its documents have stopped: a rebuild costs
# ~20 tensor operations, and carrying a stopped document one more iteration ~1/150 of that; the
# sum of the two is least near 4 on CPU.
_REBUILD_EVERY = 4


@dataclass(frozen=True)
class TokenBlock:
    """Documents of a batch, each as a padded row of its distinct codewords and their counts.

    Attributes
    ----------
    docs : tensor of shape (n_docs,), int64
        The documents' rows in the batch, shortest document first.
    cols : tensor of shape (n_docs, n_slots), int64
        Batch-codeword index of each (document, slot); padding slots hold ``n_words`` (one past
        the last codeword).
    counts : tensor of shape (n_docs, n_slots), the E-step's dtype
        n_dw of each slot; padding slots hold 0.
    lengths : ndarray of shape (n_docs,), int64
        Each document's number of distinct codewords (slots before the padding), on the host.
    word_ptr, word_docs : tensors of shape (n_words + 1,) and (nnz,), int32
        The counts by codeword (CSR of the transpose): codeword w has its tokens in the
        documents ``word_docs[word_ptr[w]:word_ptr[w + 1]]`` (indices into `docs`) ...
    word_slots : tensor of shape (nnz,), int64
        ... at the flat (document x n_slots + slot) positions ``word_slots[...]``.
    """

    docs: torch.Tensor
    cols: torch.Tensor
    counts: torch.Tensor
    lengths: np.ndarray
    word_ptr: torch.Tensor
    word_docs: torch.Tensor
    word_slots: torch.Tensor


def token_blocks(X: sp.csr_matrix, n_topics: int, device: torch.device,
                 max_elements: int | None = None, dtype: torch.dtype = torch.float64
                 ) -> list[TokenBlock]:
    """Split a batch into blocks of documents of similar length (padding stays small).

    Documents are sorted by their number of distinct codewords and cut into blocks whose padded
    tensor (n_docs x n_slots x n_topics) holds at most `max_elements` (default
    ``BLOCK_ELEMENTS[device.type]``); a longer document gets a block of its own. Stored zeros
    are dropped.

    Parameters
    ----------
    X : sparse matrix of shape (n_docs, n_words)
        Counts over the batch's active codewords (CSR).
    n_topics : int
    device : torch.device
    max_elements : int, optional
    dtype : torch.dtype
        Of the counts: the E-step's.

    Returns
    -------
    list of TokenBlock
        Covering every document once (empty documents included).
    """
    budget = max_elements or BLOCK_ELEMENTS.get(device.type, BLOCK_ELEMENTS["cuda"])
    X = sp.csr_matrix(X)
    if not X.has_canonical_format or not np.all(X.data):
        X = X.copy()  # the caller's matrix stays as it is
        X.sum_duplicates()
        X.eliminate_zeros()
    lengths = np.diff(X.indptr)
    order = np.argsort(lengths, kind="stable")
    # Padded elements of the block order[start:i + 1]: (i + 1 - start) x the length of its last
    # (longest) document x n_topics, which grows with i: the block ends where it passes budget.
    padded_length = np.maximum(lengths[order], 1) * n_topics
    blocks: list[TokenBlock] = []
    start = 0
    while start < order.shape[0]:
        size = np.arange(1, order.shape[0] - start + 1) * padded_length[start:]
        stop = start + max(int(np.searchsorted(size, budget, side="right")), 1)
        blocks.append(_block(X, order[start:stop], device, dtype))
        start = stop
    return blocks


def _block(X: sp.csr_matrix, docs: np.ndarray, device: torch.device,
           dtype: torch.dtype) -> TokenBlock:
    """The `TokenBlock` of rows `docs` of X."""
    rows = X[docs]
    lengths = np.diff(rows.indptr).astype(np.int64)
    n_slots = max(int(lengths.max()), 1)
    position = np.arange(rows.nnz) + np.repeat(np.arange(docs.shape[0]) * n_slots
                                               - rows.indptr[:-1], lengths)
    cols = np.full(docs.shape[0] * n_slots, X.shape[1], dtype=np.int64)
    counts = np.zeros(docs.shape[0] * n_slots, dtype=np.float64)
    cols[position] = rows.indices
    counts[position] = rows.data
    # The transpose as CSR, carrying each token's flat position (scipy's O(nnz) conversion).
    by_word = sp.csr_matrix((position, rows.indices, rows.indptr), shape=rows.shape).T.tocsr()
    return TokenBlock(
        docs=torch.as_tensor(docs, dtype=torch.int64, device=device),
        cols=torch.as_tensor(cols.reshape(-1, n_slots), device=device),
        counts=torch.as_tensor(counts.reshape(-1, n_slots), dtype=dtype, device=device),
        lengths=lengths,
        word_ptr=torch.as_tensor(by_word.indptr, dtype=torch.int32, device=device),
        word_docs=torch.as_tensor(by_word.indices, dtype=torch.int32, device=device),
        word_slots=torch.as_tensor(by_word.data, dtype=torch.int64, device=device))


def slot_table(word_topic: torch.Tensor) -> torch.Tensor:
    """exp(E log β) of a batch's codewords and, last, a row of ones for padding slots (their
    normaliser stays positive; their count is 0): (n_words + 1, n_topics).

    Its memory layout decides how `gather_topic_slots` lays out the working set, the one
    torch's two products of an iteration read fastest for the dtype, measured on CPU. In
    float64 either layout is as fast, and the table is row-major: gathering its rows is the
    cheapest gather (~4x a transposing one). In float32 the slot-major layout makes the first
    product ~3x slower, and the table is column-major: its columns are gathered topic-major.
    """
    table = torch.cat([word_topic, word_topic.new_ones(word_topic.shape[0], 1)], dim=1).T
    return table.contiguous() if word_topic.dtype == torch.float64 else table


def gather_topic_slots(table: torch.Tensor, cols: torch.Tensor, width: int,
                       out: torch.Tensor) -> torch.Tensor:
    """exp(E log β) at the first `width` slots of some documents: a view (n_docs, K, width).

    Stored slot-major, (documents x width) x K, from a row-major table, and topic-major,
    K x (documents x width), from a column-major one (see `slot_table`); the products read
    either view without a copy.

    Parameters
    ----------
    table : tensor of shape (n_words + 1, n_topics)
        From `slot_table`.
    cols : tensor of shape (n_docs, n_slots), int64
        `TokenBlock.cols` of the documents (n_slots >= width).
    out : tensor of at least n_docs x n_topics x width elements
        The storage written.
    """
    n_docs, n_topics = cols.shape[0], table.shape[1]
    index = cols[:, :width].reshape(-1)
    storage = out[:n_docs * width * n_topics]
    if table.is_contiguous():
        torch.index_select(table, 0, index, out=storage.view(-1, n_topics))
        return storage.view(n_docs, width, n_topics).transpose(1, 2)
    torch.index_select(table.T, 1, index, out=storage.view(n_topics, -1))
    return storage.view(n_topics, n_docs, width).permute(1, 0, 2)


def _index(positions: np.ndarray, device: torch.device) -> torch.Tensor:
    """Host positions (int64) as an index tensor on `device`."""
    return torch.from_numpy(positions).to(device)


class WorkingSet:
    """The documents of a block that iterate together, one per row, at most ``capacity``.

    Documents enter in block order (shortest first). The E-step runs `CHECK_EVERY` iterations
    between looks at the host, each writing its γ into ``history``. `check` finds, per running
    row, the first of those iterations after which the document stopped (Σ_k |Δγ_dk| under
    the limit, or ``max_iterations`` done), records that γ into the block's fitted γ and
    freezes the row. A frozen row goes on iterating, unread, until the next `rebuild`: that
    costs less than keeping its γ fixed each iteration. When 1/`_REBUILD_EVERY` of the rows are
    frozen, `rebuild` makes rows for the running documents and the next queued ones. A
    document in a row has done ``t - start`` iterations. The rows hold the slots of the longest
    document in the working set only, in the layout of `gather_topic_slots`, so that the batched
    products need no copies; per-row tensors keep a singleton middle dimension, the shape those
    products take and give.

    Attributes the E-step reads: ``topic_slot`` (n, K, width) exp(E log β) per slot and its
    transpose ``slot_topic``; ``counts`` (n, 1, width); ``buffer`` (n, 1, width) scratch;
    ``history`` (CHECK_EVERY + 1, n, 1, K) γ before and after each iteration since the last
    look, and ``steps``, its slots 1 on; ``theta`` (n, 1, K) exp(E log θ) (shifted by
    ``shift``, (n, 1, 1), or None: see `e_step`).
    """

    def __init__(self, block: TokenBlock, table: torch.Tensor, shift: torch.Tensor | None,
                 gamma: torch.Tensor, capacity: int, max_iterations: int) -> None:
        self._block, self._table, self._capacity = block, table, capacity
        self._max_iterations = max_iterations
        # What a document brings into its row, shaped as the rows.
        self._shift0, self._gamma0 = shift, gamma.unsqueeze(1)
        self._theta0 = shifted_exp(torch.digamma(self._gamma0))
        n_topics, n_slots = table.shape[1], block.cols.shape[1]
        self._slots = table.new_empty(capacity * n_slots * n_topics)  # storage of topic_slot
        self._flat = table.new_empty(capacity * n_slots)  # storage of buffer
        self._past = table.new_empty((CHECK_EVERY + 1) * capacity * n_topics)  # of history
        self._queued = 0  # the next block document to enter
        self.doc = np.zeros(0, dtype=np.int64)  # the block document in each row
        self.start = np.zeros(0, dtype=np.int64)  # the iteration before its first
        self.running = np.zeros(0, dtype=bool)
        self.t = 0  # iterations done by the working set
        self.next_cap = 0  # no document reaches max_iterations before this iteration
        self.history = gamma.new_empty(CHECK_EVERY + 1, 0, 1, n_topics)
        self.theta = gamma.new_empty(0, 1, n_topics)
        self.shift = None if shift is None else shift.new_empty(0, 1, 1)
        self.n = self.n_stopped = self.width = 0  # rows, frozen ones, slots per row

    def check(self, limit: float, fitted: torch.Tensor) -> bool:
        """Stop the running documents that stopped during the last `CHECK_EVERY` iterations.

        Iteration j (1..CHECK_EVERY) of those wrote its γ into ``history[j]``; ``history[0]``
        holds the γ before them. A document stops after the first iteration whose
        Σ_k |Δγ_dk| is under `limit` or that is its ``max_iterations``-th, and `fitted`
        (n_docs, n_topics) gets that γ. Moves the last γ to ``history[0]`` for the next
        iterations and returns whether to `rebuild` now.
        """
        history = self.history
        change = (history[1:] - history[:-1]).abs_().sum(3)  # (CHECK_EVERY, n, 1)
        done = change.view(CHECK_EVERY, self.n).cpu().numpy() < limit
        if self.t >= self.next_cap:  # a document may have reached max_iterations
            after = np.arange(self.t - CHECK_EVERY + 1, self.t + 1)[:, None]
            done |= after - self.start >= self._max_iterations
        done &= self.running
        history[0].copy_(history[-1])
        stopping = np.flatnonzero(done.any(0))
        if not stopping.shape[0]:
            return False
        device = self._table.device
        # Row r's γ after its iteration j is row j * n + r of the history (as a matrix).
        at = (done[:, stopping].argmax(0) + 1) * self.n + stopping
        fitted.index_copy_(0, _index(self.doc[stopping], device),
                           history.view(-1, history.shape[-1]).index_select(0, _index(at, device)))
        self.running[stopping] = False
        self.n_stopped += stopping.shape[0]
        due = self.n_stopped == self.n or self.n_stopped * _REBUILD_EVERY >= self.n
        if self.t >= self.next_cap and not due:
            self.next_cap = int(self.start[self.running].min()) + self._max_iterations
        return due

    def rebuild(self) -> None:
        """Make rows for the running documents and for queued ones up to the capacity."""
        device = self._table.device
        n_docs = self._block.cols.shape[0]
        kept = np.flatnonzero(self.running)
        entering = np.arange(self._queued, min(n_docs, self._queued + self._capacity
                                               - kept.shape[0]))
        self._queued += entering.shape[0]
        self.doc = np.concatenate([self.doc[kept], entering])
        self.start = np.concatenate([self.start[kept], np.full_like(entering, self.t)])
        self.n, self.n_stopped = self.doc.shape[0], 0
        self.running = np.ones(self.n, dtype=bool)
        kept_t, entering_t = _index(kept, device), _index(entering, device)
        # New tensors: the kept rows' γ is in the history, which is overwritten below.
        gamma, self.theta = (
            torch.cat([now.index_select(0, kept_t), start.index_select(0, entering_t)])
            for now, start in ((self.history[0], self._gamma0), (self.theta, self._theta0)))
        if self._shift0 is not None:
            self.shift = torch.cat([self.shift.index_select(0, kept_t),
                                    self._shift0.index_select(0, entering_t)])
        if not self.n:
            return
        self.next_cap = int(self.start.min()) + self._max_iterations
        docs = _index(self.doc, device)
        self.width = width = int(self._block.lengths[self.doc].max(initial=1))
        n_topics = self._table.shape[1]
        self.topic_slot = gather_topic_slots(self._table, self._block.cols.index_select(0, docs),
                                             width, self._slots)
        self.slot_topic = self.topic_slot.transpose(1, 2)
        self.counts = self._block.counts.index_select(0, docs)[:, :width].unsqueeze(1)
        self.buffer = self._flat[:self.n * width].view(self.n, 1, width)
        self.history = self._past[:(CHECK_EVERY + 1) * self.n * n_topics].view(
            CHECK_EVERY + 1, self.n, 1, n_topics)
        self.history[0].copy_(gamma)
        self.steps = self.history[1:].unbind(0)

    def slot_ratios(self, theta: torch.Tensor) -> torch.Tensor:
        """n_dw / normaliser_dw at every slot of the block, with θ `theta` (n_docs, n_topics):
        shape (n_docs, n_slots), 0 at padding. Computed a capacity of documents at a time in
        the working set's storage, after the E-step."""
        cols, counts, lengths = self._block.cols, self._block.counts, self._block.lengths
        ratios = torch.zeros_like(counts)
        for first in range(0, cols.shape[0], self._capacity):
            last = min(first + self._capacity, cols.shape[0])
            width = int(lengths[first:last].max(initial=1))
            slots = gather_topic_slots(self._table, cols[first:last], width, self._slots)
            norm = torch.bmm(theta[first:last].unsqueeze(1), slots)
            torch.div(counts[first:last, :width], norm.squeeze(1), out=ratios[first:last, :width])
        return ratios
