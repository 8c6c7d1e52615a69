"""EDT comparison in one process (ours vs scipy vs the ``edt`` package).

    .venv/bin/python benches/bench_edt.py [--quick]

Thin wrapper over ``hevc-otpa bench edt`` (``hevc_otpa/bench.py``).
"""

import sys

from hevc_otpa.bench import main

if __name__ == "__main__":
    raise SystemExit(main(["edt", *sys.argv[1:]]))
