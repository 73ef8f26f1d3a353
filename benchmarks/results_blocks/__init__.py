"""The renderers of docs/results.md's generated blocks, one module per subject.

Each renderer takes a record of benchmarks/results/ (its JSON, loaded) and returns the block's
text: the table, then the line naming the command that wrote the record. The page's driver,
benchmarks/results_page.py, maps each block's name to its record and renderer; the modules here
import only :mod:`results_blocks.common` and the benchmark scripts whose tables they reuse.
"""
