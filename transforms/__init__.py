"""Pure functions over arrays: poses, key objects, QSRs, intervals, interval graphs, codewords, documents."""
