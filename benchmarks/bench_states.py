"""Size and write time of the named states a product stores (docs/states.md, "What it costs").

    python benchmarks/bench_states.py runs/aniso-N2000-s1/hertz/triax_P800_I1e-3.h5 [more products]

For each state of each product: the contacts, the bytes on disk of its contact table and of its
position frame (gzip level 4 + shuffle, as written) against the raw bytes, and the time to build
the table from contact arrays (``contacts.contact_table``), to pack it into a stage's meta
(``states.pack``: the peak's, at every record that raises the largest q/p) and to write it
(``RunWriter.write_state``, into a scratch file); then the product's total added bytes (every
contact table, ``wall_id``, and the position frames a product did not hold before: all of a
compressed product's, the triaxial peak's).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from postprocess.contract import contacts, schema  # noqa: E402 (after the path set-up)
from postprocess.contract.h5md import Product  # noqa: E402
from postprocess.contract.writer import RunWriter  # noqa: E402
from yade_scripts.stages import states  # noqa: E402
from timing import best_of  # noqa: E402 (benchmarks/, the script's folder)

#: the position frames each product kind held before it stored its states (docs/states.md)
FRAMES_BEFORE = {"settle": ("initial", "final"), "compress": (), "triaxial": ("confined", "final")}


def arrays_of(st):
    """The contact arrays a recorder would hand :func:`contacts.contact_table`, from a stored state."""
    is_pp, rows = contacts.table_arrays(st["contacts"], st["ids"])
    c = st["contacts"]
    pp = {"i": rows[is_pp, 0], "j": rows[is_pp, 1], "fn": c["force_normal"][is_pp], "fs": c["force_tangential"][is_pp]}
    w = ~is_pp
    where = {int(st["wall_id"][a, s]): (a, s) for a in range(3) for s in range(2)} if st["wall_id"] is not None else {}
    ax_side = np.array([where[int(b)] for b in c["id"][w, 0]], int).reshape(-1, 2)
    wall = {"i": rows[w, 1], "axis": ax_side[:, 0], "side": ax_side[:, 1], "fn": c["force_normal"][w],
            "fs": c["force_tangential"][w]}
    return pp, wall



def one_state(p, name, scratch):
    """The row of one state: contacts, bytes on disk (table, frame), raw bytes, times [ms]."""
    st = p.state(name)
    g = p.f[schema.state_path(name)]
    table_disk = sum(d.id.get_storage_size() for d in g.values())
    table_raw = sum(d[()].nbytes for d in g.values())
    steps = p.f[schema.SPHERES]["position/step"][()]
    frame_disk = p.f[schema.SPHERES]["position/value"].id.get_storage_size() / len(steps)
    pp, wall = arrays_of(st)
    mu, tol = st["attrs"]["mu"], st["attrs"]["sliding_tol"]
    t_table, tab = best_of(lambda: contacts.contact_table(st["ids"], st["radius"], st["positions"], st["edges"], pp,
                                                          wall, st["wall_id"], mu, tol))
    t_pack, _ = best_of(lambda: {k: states.pack(v) for k, v in tab.items()})
    w = RunWriter(scratch, kind="triaxial")
    w.write_particles(st["ids"], st["radius"])
    t_write, _ = best_of(lambda: (w.write_state(name, st["step"], st["time"], tab, st["edges"], mu, tol), w.flush()))
    w.close()
    return {"state": name, "contacts": len(tab["id"]), "table_disk": table_disk, "table_raw": table_raw,
            "frame_disk": frame_disk, "frame_raw": st["positions"].nbytes, "ms_table": 1e3 * t_table,
            "ms_pack": 1e3 * t_pack, "ms_write": 1e3 * t_write}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("products", nargs="+")
    a = ap.parse_args(argv)
    print(f"{'product':<40} {'state':<9} {'contacts':>8} {'table kB':>9} {'raw kB':>7} {'frame kB':>9} "
          f"{'table ms':>9} {'pack ms':>8} {'write ms':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for path in a.products:
            with Product(path) as p:
                added = p.f[schema.WALL_ID].id.get_storage_size() if schema.WALL_ID in p.f else 0
                frames = len(p.f[schema.SPHERES]["position/step"])
                new_frames = max(0, frames - len(FRAMES_BEFORE.get(p.kind, ())))
                for name in p.states():
                    r = one_state(p, name, os.path.join(tmp, "s.h5"))
                    added += r["table_disk"]
                    print(f"{os.path.relpath(path):<40} {name:<9} {r['contacts']:>8} {r['table_disk'] / 1e3:>9.1f} "
                          f"{(r['table_raw']) / 1e3:>7.1f} {r['frame_disk'] / 1e3:>9.1f} {r['ms_table']:>9.2f} "
                          f"{r['ms_pack']:>8.2f} {r['ms_write']:>9.2f}")
                added += new_frames * r["frame_disk"]
                print(f"{os.path.relpath(path):<40} added by the states: {added / 1e6:.3f} MB, {new_frames} new "
                      f"position frame(s) "
                      f"(file {os.path.getsize(path) / 1e6:.3f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
