"""coupler.memory: the allocator keeps freed whole-plate arrays instead of faulting in new pages."""

import subprocess
import sys

import pytest

# 50 temporaries of the thesis lattice's size (100 800 x 3 doubles, 2.4 MB) in a loop, as a
# coupling window makes them; prints the minor page faults of the loop after a warm-up
LOOP = """
import resource, sys
import numpy as np
if sys.argv[1] == "keep":
    from coupler.memory import keep_freed_memory
    assert keep_freed_memory()
a = np.random.default_rng(0).normal(size=(100800, 3)); b = a + 1.0
for _ in range(5):
    np.abs(a - b)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(50):
    np.abs(a - b)
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def _faults(mode: str) -> int:
    out = subprocess.run([sys.executable, "-c", LOOP, mode], capture_output=True, text=True,
                         check=True)
    return int(out.stdout.strip())


def test_freed_arrays_are_reused_without_new_page_faults():
    default = _faults("default")
    if default < 50 * 100:  # this C library already keeps them: nothing to show
        pytest.skip(f"the default allocator faulted only {default} pages in 50 temporaries")
    kept = _faults("keep")
    # each temporary is 590 pages; kept, the loop reuses the same heap blocks
    assert kept < 0.02 * default, (kept, default)
