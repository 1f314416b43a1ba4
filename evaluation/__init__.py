"""dtwm_eval: the paper's evaluation protocol (metrics, statistics, tables, figures)."""
