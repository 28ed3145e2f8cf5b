"""Learners that turn demonstrations into motion-phase bounds (paper 002 random forest,
paper 004 PHMM-GMR, paper 000 peephole LSTM; later SVM search and the Q-matrix).

Nothing is implemented yet: the random forest arrives with issue 6.
"""
