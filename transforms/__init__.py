"""Pure functions over arrays: poses, key objects, QSRs, intervals, graphs, codewords, documents."""
