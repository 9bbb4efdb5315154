"""``gpfem bench``: error against run time, stability on extreme cases, and scaling.

Each study runs cases through the normal driver (``simulation.run_case``) with ``--set``
overrides, collects their ``summary.json`` and writes a CSV, a markdown table and plots
(``report``); ``docs`` assembles ``docs/benchmarks.md`` from the three result folders.
The benchmarks time; the tests only check that the short versions run and that their
numbers are consistent.
"""

from .runner import BenchRun, run_one

__all__ = ["BenchRun", "run_one"]
