# stage=report: compare finished runs from MLflow in a Markdown table and a PNG chart (report.md, report.png); a
# multirun writes it when its last job ends. Every key is the declared default (graspexp.tracking.report).
