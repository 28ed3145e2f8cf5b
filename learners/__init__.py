"""Learners that turn demonstrations into motion-phase bounds (paper 002 random forest,
paper 004 PHMM-GMR, paper 000 peephole LSTM; later SVM search and the Q-matrix).

Here so far: the segmentation of recorded episodes into paper 002's three phases
(``learners.segmentation``) and the feature table of their 14 parameters per phase
(``learners.features``). The random forest arrives with issue 6.
"""
