"""The proof runner behind `hprl-verify`: Nagini over every annotated module, cached, with
a proof certificate per proved module that the shield loader checks.

- A module is annotated when it imports `nagini_contracts`. Each is verified itself: a
  module that imports another only trusts the other's contracts (NAGINI.md), so it is
  proved only when every annotated module it imports is proved too (`requires`).
- What the verifier reads is a private copy of exactly the bytes that were hashed (the
  module and the modules it imports): a file changed during the run cannot be proved in
  place of the hashed one.
- All modules of a run go to one long-lived verifier process (`nagini_server.py` in
  Nagini's venv): the JVM start (~25 s cold) is paid once per run, not per file. With
  `keep_warm` that process outlives the run, on a Unix socket, and the next runs use it.
- A result is cached under the sha256 of the module, of the modules it imports from the
  verified tree (transitively), of the options, of Nagini's version and of the provers
  (z3's binary and version, Java's version): an unchanged tree answers from the cache
  without starting a JVM.
- A proved module gets a certificate `__proofs__/<module>.json` beside it; `certified(path)`
  checks one (docs/verify.md).

One module per step: `modules` (what is verified and its key), `verifier` (the process),
`results` (what Nagini said), `certificates`, `runner` (a run).
"""

from hprl.verify.certificates import (
    CERTIFICATE_FORMAT,
    certificate_path,
    certificate_problem,
    certified,
)
from hprl.verify.modules import (
    OPTIONS,
    Module,
    cache_key,
    dependencies,
    discover,
    imported_sources,
    module_options,
)
from hprl.verify.results import Diagnostic, ModuleResult, Obligation, Report, Status
from hprl.verify.runner import default_cache_dir, run
from hprl.verify.verifier import answers, socket_dir, stop_warm, warm_socket

__all__ = [
    "CERTIFICATE_FORMAT", "OPTIONS", "Diagnostic", "Module", "ModuleResult", "Obligation",
    "Report", "Status", "answers", "cache_key", "certificate_path", "certificate_problem",
    "certified", "default_cache_dir", "dependencies", "discover", "imported_sources",
    "module_options", "run", "socket_dir", "stop_warm", "warm_socket",
]
