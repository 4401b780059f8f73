"""The stand-in for ``make`` of the campaign tests (``fake_make.py`` in the test's folder, written by
the ``fake_make`` fixture of conftest.py): it writes each product at the layout's path after a short
sleep, recording its input's identity as a stage does, and logs when it ran (:func:`calls`)."""
import json

FAKE_MAKE = r'''#!{py}
"""Stand-in for make: writes the product of the target the campaign asks for."""
import json, os, sys, time
sys.path.insert(0, {root!r})
from postprocess.contract.units import from_kPa
from yade_scripts.core import layout
args = [a for a in sys.argv[1:] if a != "--no-print-directory"]
while args and args[0] == "-o":
    args = args[2:]
target, kv = args[0], dict(a.split("=", 1) for a in args[1:])
run = layout.Run(kv.get("PACKING", "aniso"), int(kv.get("N", 2000)), int(kv.get("SEED", 1)), kv["MODEL"],
                 root=kv.get("RUNS", "runs"), preparation=kv.get("PREPARATION", "handover"))
path = {{"settle": run.settled, "compress": run.compressed}}.get(target, lambda: target)()
if target == "triaxial":
    path = run.triaxial(from_kPa(float(kv["P"])), float(kv["I"]))
if "STUDY_OUT" in kv:   # a setting of the study (the Makefile's $(STUDY_OUT) rule)
    target, path = "triaxial", kv["STUDY_OUT"]
t0 = time.time()
if os.environ.get("FAKE_STARTED"):   # a test that waits for its builds to have begun
    with open(os.environ["FAKE_STARTED"], "a") as fh:
        fh.write(path + "\n")
time.sleep(float(os.environ.get("FAKE_SECONDS", "0.6")))
if target == "triaxial" and kv["P"] == os.environ.get("FAKE_FAIL_P"):
    print("triaxial: UNSTABLE: kinetic energy grew 1e6x in 100 steps", file=sys.stderr)
    sys.exit(2)
os.makedirs(os.path.dirname(path), exist_ok=True)
# a stage's product records the SHA-256 of the file it read (its input) and where that is
source = {{"settle": run.packing_file(), "compress": run.settled()[:-3] + ".yade.gz",
          "triaxial": run.compressed()[:-3] + ".yade.gz"}}.get(target)
if source is not None:
    import numpy as np
    from postprocess.contract.writer import RunWriter
    import hashlib
    ident = {{"input_sha256": hashlib.sha256(open(source, "rb").read()).hexdigest(),
             "input_file": os.path.relpath(source, os.path.dirname(path))}} if os.path.exists(source) else {{}}
    w = RunWriter(path, kind={{"settle": "settle", "compress": "compress"}}.get(target, "triaxial"),
                  parameters={{"P": from_kPa(float(kv.get("P", 800))), **ident}})
    w.write_particles(np.arange(2), np.full(2, 1e-4))
    w.set_box()
    if target == "triaxial":
        w.summary(yield_reached=kv["P"] != os.environ.get("FAKE_NOT_REACHED_P"),
                  yield_q_over_p=float(kv["P"]) / 1e4, yield_q_over_p_stderr=0.001,
                  **({{"elastic_limit_q_over_p": float(kv["P"]) / 2e4, "elastic_limit_q_over_p_stderr": 0.0005}}
                     if kv["P"] == os.environ.get("FAKE_ELASTIC_P") else {{}}),
                  outside_tested_range=os.environ.get("FAKE_UNTESTED", "") if kv["P"] == os.environ.get(
                      "FAKE_UNTESTED_P") else "")
    else:   # the checkpoint the next stage reads: other bytes at every build
        open(path[:-3] + ".yade.gz", "w").write(repr(time.time()))
    w.finish()
    if target == "triaxial":   # make triaxial's JSON and PNG, drawn as make does: when missing or older
        for drawn in (path[:-3] + ".json", path[:-3] + ".png"):
            if not os.path.exists(drawn) or os.path.getmtime(drawn) < os.path.getmtime(path):
                open(drawn, "w").write(repr(time.time()))
else:
    open(path + ".part", "w").write(repr(time.time()))
    os.replace(path + ".part", path)
with open(os.environ["FAKE_LOG"], "a") as fh:
    fh.write(json.dumps({{"target": path, "start": t0, "end": time.time()}}) + "\n")
'''


def calls(folder):
    """The stand-in's runs in ``folder``: ``[{"target", "start", "end"}]`` in order."""
    with open(folder / "make.jsonl") as fh:
        return [json.loads(ln) for ln in fh]
