"""A seed's packing and states are the same on every CPU: numpy picks some loops by the CPU's SIMD features,
and its AVX-512 ``** 3`` differs from the C library's pow in the last bit. That bit moved the
Powell box's edge by 1e-16 m, and a settling's chaos turned it into another state of seed 2 at
N = 2000 (coordination 4.653 against 4.708; docs/reliability.md, "Across machines").

Checked by generating the packings twice, once with numpy's AVX-512 loops switched off
(``NPY_DISABLE_CPU_FEATURES``, read when numpy is imported, hence a subprocess): on a CPU
without AVX-512 there is nothing to switch off, and the test is skipped.
"""
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
#: a seed per generator whose packing the old ``** 3`` moved (below N = 2000 none of seeds 1-4 did)
SEEDS = {"powell": (2,), "jodrey_tory": (1,)}
N = 2000


def _env(**set_):
    """os.environ without ``NPY_DISABLE_CPU_FEATURES`` (make sets it for every process), plus ``set_``."""
    env = {k: v for k, v in os.environ.items() if k != "NPY_DISABLE_CPU_FEATURES"}
    return dict(env, PYTHONPATH=ROOT, **set_)


def avx512_features():
    """The AVX-512 loops numpy dispatches to on this CPU (the ones it allows to be switched off),
    asked of a numpy imported with none switched off."""
    code = ("from numpy.core._multiarray_umath import __cpu_dispatch__ as D, __cpu_features__ as F; "
            "print(*[k for k in D if k.startswith('AVX512') and F.get(k)])")
    out = subprocess.run([sys.executable, "-c", code], env=_env(), capture_output=True, text=True, check=True)
    return out.stdout.split()


GENERATE = """
import sys
import numpy as np
from yade_scripts.packing import {module} as G
out = {{}}
for s in {seeds}:
    got = G.generate({n}, s)
    out.update({{f"{{s}}_{{i}}": np.asarray(v) for i, v in enumerate(got[:3])}})
np.savez(sys.argv[1], **out)
"""


def generated(module, path, disabled):
    env = _env(NPY_DISABLE_CPU_FEATURES=",".join(disabled)) if disabled else _env()
    code = GENERATE.format(module=module, seeds=SEEDS[module], n=N)
    subprocess.run([sys.executable, "-c", code, str(path)], check=True, env=env, cwd=ROOT, timeout=600)
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("module", sorted(SEEDS))
def test_a_seeds_packing_does_not_depend_on_the_cpus_simd(module, tmp_path):
    off = avx512_features()
    if not off:
        pytest.skip("this CPU has no AVX-512: numpy's loops are the portable ones already")
    a = generated(module, tmp_path / "on.npz", [])
    b = generated(module, tmp_path / "off.npz", off)
    differ = [k for k in a if not np.array_equal(a[k], b[k])]
    assert not differ, f"{module}: {differ} differ with numpy's AVX-512 loops on and off"


def test_every_process_make_runs_has_numpys_avx512_loops_off():
    """The compression's own numpy arithmetic moves with AVX-512 too (aniso-dense seed 2: ε 0.0295
    with the loops on, 0.0238 with them off as on an AVX2 host; docs/reliability.md): make switches
    off every AVX-512 loop this CPU has, for the stages and every other process it runs."""
    if not avx512_features():
        pytest.skip("this CPU has no AVX-512: numpy's loops are the portable ones already")
    show = ('show-npy: ; @$(PY) -c "from numpy.core._multiarray_umath import __cpu_dispatch__ as D, '
            '__cpu_features__ as F; print(*[k for k in D if F[k]])"')
    out = subprocess.run(["make", "-s", "--no-print-directory", "--eval", show, "show-npy"], cwd=ROOT, env=_env(),
                         capture_output=True, text=True, check=True, timeout=60)
    on = out.stdout.split()
    assert "AVX2" in on and not [k for k in on if k.startswith("AVX512")], on
