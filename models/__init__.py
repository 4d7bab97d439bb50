"""Pure numerics: term-frequency matrices, LSA, Gibbs LDA, online VB, baselines, evaluation."""
