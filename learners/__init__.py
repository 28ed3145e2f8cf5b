"""Learners that turn demonstrations into motion-phase bounds (paper 002 random forest,
paper 004 PHMM-GMR, paper 000 peephole LSTM; later SVM search and the Q-matrix).

- ``learners.segmentation``, ``learners.features``: recorded episodes -> feature table;
- ``learners.table``: the table as learners see it (environment x, goal variables g);
- ``learners.base``: the interface (``BoundLearner``) and joblib persistence;
- ``learners.random_forest``: paper 002's random forest; ``learners.interquartile``: the
  ``fixed`` condition; ``learners.registry``: learners by name.
"""
