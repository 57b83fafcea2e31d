"""Review and evidence: run metrics, run reports, controller comparisons, the batch Monte
Carlo runner and the gain-tuning procedure."""
