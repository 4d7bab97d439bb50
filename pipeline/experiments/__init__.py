"""The paper's experiments on a warehouse: the corpora, the methods, and what a run records.

Modules, one job each:

- :mod:`.core`: errors, corpora, model seeds and the methods (random, k-means, LSA, LDA, SVM);
- :mod:`.records`: the gold rows a run writes, and its run ids;
- :mod:`.summary`: mean and spread over model seeds;
- :mod:`.heldout`: held-out perplexity of LDA;
- :mod:`.exp1`: Experiment 1, the paper's Table 1, on annotated *clip* documents;
- :mod:`.exp2`: Experiment 2A (clip topics against *concat* topics, an observation's clips
  joined) and 2B (topics of *whole* observations against the labels);
- :mod:`.exp3`: Experiment 3, incremental VB against batch LDA (Table 3);
- :mod:`.vb_study`: Experiment 3's online VB under a grid of ``[vb]`` settings;
- :mod:`.encoding`: clips encoded again in memory, under other encoder parameters;
- :mod:`.sensitivity`: the sensitivity study (Table 2);
- :mod:`.paper`: the paper's published figures;
- :mod:`.report`: the figures as text lines, the paper's beside ours.

Nothing is imported here, so that ``pipeline.experiments.exp1`` does not pull in torch.

Topic counts (a decision; the paper says "the optimal values found [at the elbow] are ... 11 for
the Mobile Robot Dataset", which is also its number of classes): LDA gets K = the number of
distinct annotated labels among the clip documents, so that LDA is judged on its topics rather
than on a rank estimate; the LSA rank is picked at the elbow as the paper does
(``models.lsa_rank`` fixes the rank instead), and the elbow's scree data are reported. k-means
clusters the rows of the term-frequency matrix with k = that rank, the paper's baseline ("the
number of clusters is set to the optimum number found using the eigenvalue decomposition").
The random baseline draws from K clusters too.

Where runs are stored (a rule): experiments are not tied to one night, so each run is written
under the partition date of the *latest* data date used, i.e. the newest ``documents``
partition among the documents of the corpus. The run id is ``<experiment>:<method>:<fp>`` with
``fp`` the fingerprint of the input corpus (documents, codewords, counts) and the method's
parameters, so a rerun on the same inputs replaces its rows and a run on other inputs (more
days, another filter, another grid point, other seeds) is kept beside it; a run over several
model seeds writes one run per seed, ``...:seed<s>`` (:mod:`.records`). Rows of other runs in
the same partitions (the nightly VB run, object-map evaluations) are kept: an experiment reads
each gold partition, drops only its own run ids, and writes the partition back
(:meth:`warehouse.lake.Warehouse.replace_rows`, which the nightly model stage uses too).
"""
