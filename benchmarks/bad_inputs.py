"""Run every row of the bad-input catalogue through the API and the CLI; print the table.

The rows are the test data of ``tests/test_bad_inputs.py`` (``CONFIG_CASES`` and
``RUN_CASES``); each runs in its own temporary directory exactly as the test runs it, and
the row's expectation is checked too (column "ok").  The markdown table printed here is
the one in ``docs/bad_inputs.md``::

    python benchmarks/bad_inputs.py > /tmp/table.md        # about a minute

Temporary paths are printed as ``$TMP``, the repository as ``.``.
"""

from __future__ import annotations

import argparse
import importlib.util
import logging
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

def _catalogue():
    spec = importlib.util.spec_from_file_location("bad_inputs_cases",
                                                  ROOT / "tests" / "test_bad_inputs.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod

def _cell(text: str, tmp: Path) -> str:
    text = str(text).replace(str(tmp), "$TMP").replace(str(ROOT) + "/", "./")
    text = text.strip().replace("|", "\\|").replace("\n", "<br>")
    return text or "-"

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-k", default="", help="only rows whose id contains this")
    args = ap.parse_args(argv)
    logging.disable(logging.WARNING)  # the planner's warnings are not part of the messages
    cat = _catalogue()
    rows, n_bad = [], 0
    t0 = time.perf_counter()
    for case in cat.CONFIG_CASES:
        if args.k not in case.id:
            continue
        with tempfile.TemporaryDirectory() as d:
            tmp = Path(d)
            o = cat.run_config_case(case, tmp)

            cli = o["cli"]
            ok = (o["api"] == "ConfigError" and re.search(case.match, o["message"])
                  and all(rc == 2 and o["message"] in err for rc, _, err in cli.values())
                  and not o["created"])
            n_bad += not ok
            rows.append((case.category, f"{case.tool}: {case.what}", o["api"],
                         ", ".join(f"{rc} ({cmd})" for cmd, (rc, _, _) in cli.items()),
                         _cell(o["message"], tmp), "yes" if ok else "**NO**"))
    for case in cat.RUN_CASES:
        if args.k not in case.id:
            continue
        with tempfile.TemporaryDirectory() as d:
            tmp = Path(d)
            o = case.run(tmp)
            try:
                case.expect(o)
                ok = True
            except AssertionError:
                ok = False
            n_bad += not ok
            what = case.what + (f" ({o['how']})" if o.get("how") else "")
            msg = o.get("message", "")
            if case.notes:
                msg = f"{msg}\n[{case.notes}]" if msg else f"[{case.notes}]"
            rows.append((case.category, what, o["api"], str(o["cli"]), _cell(msg, tmp),
                         "yes" if ok else "**NO**"))
    print("| # | category | bad input | API | CLI exit | message (CLI stderr) | as expected |")
    print("|---|---|---|---|---|---|---|")
    for i, r in enumerate(rows, 1):
        print(f"| {i} | " + " | ".join(_cell(c, Path("/nonexistent")) if j < 4 else c
                                      for j, c in enumerate(r)) + " |")
    print(f"\n{len(rows)} bad inputs, {len(rows) - n_bad} as expected; "
          f"{time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 1 if n_bad else 0

if __name__ == "__main__":
    sys.exit(main())
