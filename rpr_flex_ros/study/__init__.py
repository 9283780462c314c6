"""The paper's study and the analysis of runs: figures, tables, plots and reports (no rclpy).

paper: the study itself (the three manipulators on the Eq (22) circle) and the paper's figures;
metrics: the accuracy figures of one run from plain arrays (one definition for every caller);
analysis: recorded bags (bag.reader) aligned into runs and figured; report: the tables and the
Markdown reports; plots: the figures (matplotlib, imported when drawing).
"""
