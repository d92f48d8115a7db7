# stage=report: compare finished runs from MLflow in a Markdown table and a PNG chart (report.md, report.png).
sweep: null          # a sweep's parent run id: that sweep's jobs, the report logged to the parent; null: the whole experiment
after_sweep: true    # a multirun writes its report when its last job ends, onto its parent run (false: not)
