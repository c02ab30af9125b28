"""The shield's proof time in its two forms, same spec, same run: candidates tested with
`met` (the obligations; a product region, as shipped) against each candidate's successors
tested with `winning` (the general form, what the shipped shield was before).

    .venv/bin/python benchmarks/bench_shield_proof.py [--rounds N]

Each round is one `hprl-verify --jobs 1` run with a fresh cache: the contract stubs first
(to warm the JIT up; not counted), then both shields, one after the other in one JVM, in
an order that alternates between rounds (a warmer JIT still favours the later one).
Prints Nagini's own seconds per module and the ratio of the means.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from hprl.ltl import load_spec
from hprl.shield.game import solve
from hprl.shield.module import generate_contracts, generate_shield

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    spec = load_spec(ROOT / "specs" / "driving.ltl")
    game = solve(spec)
    forms = {"met": generate_shield(spec, game, use_met=True),
             "winning": generate_shield(spec, game, use_met=False)}
    seconds: dict[str, list[float]] = {form: [] for form in forms}
    for k in range(args.rounds):
        order = list(forms) if k % 2 == 0 else list(reversed(forms))
        with tempfile.TemporaryDirectory() as tmp:
            (Path(tmp) / "0_warmup").mkdir()
            (Path(tmp) / "0_warmup" / "driving_contracts.py").write_text(
                generate_contracts(spec, game))
            for i, form in enumerate(order, start=1):
                folder = Path(tmp) / f"{i}_{form}"
                folder.mkdir()
                (folder / "driving_shield.py").write_text(forms[form])
            out = subprocess.run([str(BIN / "hprl-verify"), tmp, "--json", "--jobs", "1",
                                  "--cache-dir", str(Path(tmp) / "cache")],
                                 capture_output=True, text=True, check=False)
            if out.returncode != 0:
                sys.exit(f"hprl-verify failed (exit {out.returncode}):\n{out.stdout}{out.stderr}")
            for line in out.stdout.splitlines():
                record = json.loads(line)
                if "path" in record and "warmup" not in record["path"]:
                    form = Path(record["path"]).parent.name.split("_", 1)[1]
                    seconds[form].append(record["seconds"])
                    print(f"round {k + 1}: {form:8s} {record['seconds']:6.2f} s "
                          f"({record['status']})")
    met, winning = (statistics.mean(seconds[f]) for f in ("met", "winning"))
    print(f"mean over {args.rounds} rounds: met {met:.2f} s, winning {winning:.2f} s")
    print(f"ratio met / winning  {met / winning:.3f}")


if __name__ == "__main__":
    main()
