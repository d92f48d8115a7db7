"""The measured experiments behind docs/results.md, docs/samplers.md and docs/reliability.md, each a module run
from the repository root: `python -m studies.<name>`; they share benchmarks.lab with the timing scripts."""
