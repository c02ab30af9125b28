"""The long-lived Nagini verifier behind `hprl-verify`, run inside Nagini's own venv.

It runs under Python 3.12+ with only Nagini installed (its pins clash with hprl's), so it
imports nothing from hprl. JPype allows one JVM per process, so one process verifies every
module: the JVM start and Viper's prelude (~25 s cold) are paid once, not per file.

Protocol, JSON lines: stdin carries requests `{"id": N, "path": P, "base_dir": D}` until
EOF (D, the module's folder, is where its imports are looked up); stdout
carries `{"ready": true, "nagini": VERSION, "seconds": S}` once the JVM is up, then one
`{"id": N, "result": {...}}` (Nagini's `VerifyResult.to_dict()`) or `{"id": N, "error": M}`
per request, in completion order. Everything else (the JVM's and Nagini's chatter) goes
to stderr, which the caller keeps as a log.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from importlib.metadata import version
from typing import Any, TextIO

# Options of every run; hprl's cache key and certificates record the same values.
FLOAT_ENCODING = "real"  # the default leaves float operations uninterpreted


def _report_errors(errors: int) -> None:
    """Nagini's service API builds Silicon's command line without extra Viper arguments;
    append ours where both of its backends (ViperServer and direct Silicon) read it:
    `errors` per method, 0 for every error (the default reports the first), and branches
    explored in parallel (the shield's repair chain: 47 -> 43 s cold, 48 -> 32 s for a
    changed shield, docs/verify.md)."""
    import nagini_translation.verifier as verifier
    import nagini_translation.viper_server as viper_server

    build = verifier.build_silicon_backend_args

    def with_ours(viper_args: list[str], *rest: Any) -> list[str]:
        result: list[str] = build([*viper_args, f"--numberOfErrorsToReport={errors}",
                                   "--parallelizeBranches"], *rest)
        return result

    verifier.build_silicon_backend_args = with_ours
    viper_server.build_silicon_backend_args = with_ours


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--jobs", type=int, default=2, help="modules verified at once")
    parser.add_argument("--errors", type=int, default=0,
                        help="errors reported per method (0: all; 1 stops at the first)")
    args = parser.parse_args()
    # The protocol owns the real stdout; anything printed to fd 1 lands in the log.
    out: TextIO = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    lock = threading.Lock()

    def send(message: dict[str, Any]) -> None:
        with lock:
            out.write(json.dumps(message) + "\n")
            out.flush()

    start = time.monotonic()
    _report_errors(args.errors)
    from nagini_translation.service import VerificationService

    service = VerificationService(float_encoding=FLOAT_ENCODING)
    send({"ready": True, "nagini": version("nagini"), "seconds": time.monotonic() - start})

    def verify(request: dict[str, Any]) -> None:
        try:
            result = service.verify(request["path"], base_dir=request.get("base_dir"))
            send({"id": request["id"], "result": result.to_dict()})
        except Exception as err:  # one module's crash must not lose the others' results
            send({"id": request["id"], "error": f"{type(err).__name__}: {err}"})

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for line in sys.stdin:
            if line.strip():
                pool.submit(verify, json.loads(line))
    service.shutdown()
    out.close()
    os._exit(0)  # the JVM's non-daemon threads would otherwise keep the process alive


if __name__ == "__main__":
    main()
