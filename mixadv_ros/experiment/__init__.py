"""The paper's experimental protocol and its analysis (Sec. VI).

``stats`` owns the measured data (``TestResult``, ``ForceRecord``) and the statistics the
paper reports: the two-way ANOVA (object x learner), post-hoc Tukey HSD tests, per-object
learner comparisons and the force-classification table (Table II). ``report`` turns them
into CSV files, a markdown report beside the paper's numbers, and the paper's figures.
"""
