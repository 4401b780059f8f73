#!/usr/bin/env bash
# Idempotent set-up: installs what the laboratory needs on Debian 12, nothing if it is there.
# Called by `make setup` (a stamp file makes every other target depend on it).
# Interpreter policy: everything runs under Debian's /usr/bin/python3, the interpreter
# Debian's YADE is built for; its numpy/scipy/h5py/matplotlib/pytest come from apt too,
# so the versions match YADE's. The few PyPI packages apt lacks (PIP_PACKAGES) go into
# .venv, a venv of that same interpreter with --system-site-packages (YADE and apt's
# packages stay importable, Debian's pip refuses the system); the Makefile runs
# .venv/bin/python. `emt` needs numpy and scipy only (pip install . in any Python >= 3.10
# works for it alone).
set -euo pipefail
APT_PACKAGES=(yade python3-venv python3-h5py python3-numpy python3-scipy python3-matplotlib python3-pytest make git
  slurmctld slurmd slurm-client  # slurm*: the local cluster the campaign tests submit to
  python3-pytest-xdist  # make test runs its test files on two processes (TEST_JOBS)
  python3-statsmodels)  # weighted fits with parameter intervals: the locus statistics (docs/loci.md)
missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]} with apt-get" >&2
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi
# Python packages beyond apt, pip-installed into the venv as "name==version", --no-deps:
# their dependencies (numpy, scipy) are apt's, which YADE is built against
#   ruptures: change-point detection, the plateau detector's method "pelt" (docs/plateau.md)
PIP_PACKAGES=(ruptures==1.1.10)
VENV="$(cd "$(dirname "$0")/.." && pwd)/.venv"
[ -x "$VENV/bin/python" ] || { echo "setup: creating $VENV (--system-site-packages)" >&2;
                              /usr/bin/python3 -m venv --system-site-packages "$VENV"; }
pip_missing=()
for spec in "${PIP_PACKAGES[@]}"; do
  name="${spec%%==*}"; want="${spec#*==}"
  have="$("$VENV/bin/python" -c "import importlib.metadata as m; print(m.version('$name'))" 2>/dev/null || true)"
  [ "$have" = "$want" ] || pip_missing+=("$spec")
done
if [ ${#pip_missing[@]} -gt 0 ]; then
  echo "setup: pip-installing ${pip_missing[*]} into $VENV" >&2
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps "${pip_missing[@]}"
fi
"$VENV/bin/python" - <<'PY'
import sys
sys.path.insert(1, "/usr/lib/x86_64-linux-gnu/yade-double/py")
import numpy, scipy, h5py, matplotlib, pytest  # noqa: F401
import ruptures  # noqa: F401
import statsmodels  # noqa: F401
import yade  # noqa: F401
assert numpy.__file__.startswith("/usr/lib/python3/"), f"numpy from {numpy.__file__}, not apt's"
print(f"setup: ok (python {sys.version.split()[0]} in {sys.prefix}, numpy {numpy.__version__}, "
      f"scipy {scipy.__version__}, h5py {h5py.__version__}, matplotlib {matplotlib.__version__}, "
      f"ruptures {ruptures.__version__}, yade {yade.config.version})")
PY
