"""``fembs validate MESH SID``: compare a SID's modes with the full FE model of its mesh."""

from __future__ import annotations

import argparse
import logging
import math

from fembs_py.errors import FembsError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("mesh", help="the mesh the SID was reduced from")
    p.add_argument("sid", help="the SID file (.sid.h5 or .SID_FEM)")
    p.add_argument("--material", help="as given to fembs reduce (default: read from the SID's provenance "
                   "or the mesh groups)")
    p.add_argument("--coupling", help="rbe2|rbe3 (default: from the SID's provenance, else rbe2)")
    p.add_argument("--frame", help="free|INTERFACE (default: from the SID's provenance, else free)")
    p.add_argument("--rtol", type=float, default=1e-3, help="frequency tolerance for the exit code (default 1e-3)")
    p.add_argument("--buckling", metavar="A,B",
                   help="critical compressive force between interfaces A and B, from the SID alone and from "
                   "the full FE model (needs a SID reduced with --geometric-stiffness)")
    p.add_argument("--spin", metavar="WX,WY,WZ",
                   help="eigenfrequencies at this angular velocity of the frame [rad/s], SID vs full FE "
                   "(the full model needs a held frame)")
    p.add_argument("--nfreq", type=int, default=4, help="frequencies compared by --spin (default 4)")


def _pair(text: str) -> tuple[str, str]:
    parts = [t.strip() for t in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise FembsError(f"--buckling {text!r}: expected two interface names A,B")
    return parts[0], parts[1]


def _omega(text: str) -> np.ndarray:
    import numpy as np  # here: the command line's help needs no numpy

    try:
        w = np.array([float(t) for t in text.split(",")])
    except ValueError:
        w = np.zeros(0)
    if w.shape != (3,) or not np.all(np.isfinite(w)):
        raise FembsError(f"--spin {text!r}: expected three angular velocities WX,WY,WZ in rad/s")
    return w


def _warn_other_mesh(mesh_path: str, sid_path: str, prov: dict) -> None:
    """A warning (not an error: a re-exported copy of the same mesh has another hash) if the
    mesh file is not the one the SID's provenance names."""
    from fembs_py.reduction.sid_build import file_hash

    stored = prov.get("mesh_sha256")
    if stored and file_hash(mesh_path) != stored:
        logging.getLogger("fembs.validate").warning(
            "%s is not the mesh %s was reduced from (%s, sha256 differs); a mismatch below may "
            "mean the wrong mesh", mesh_path, sid_path, prov.get("mesh", "?"))


def run(args) -> int:
    import numpy as np

    from fembs_py.fe.model import build_fe_model
    from fembs_py.mesh.read import read_mesh
    from fembs_py.reduction.validate import compare_sid
    from fembs_py.sid.io import read_sid

    from fembs_py.reduction.pipeline import eigen_band, mode_kinds

    if not (math.isfinite(args.rtol) and args.rtol > 0):
        raise FembsError(f"--rtol must be a positive relative tolerance, got {args.rtol}")
    if args.nfreq < 1:
        raise FembsError(f"--nfreq must be a positive number of frequencies, got {args.nfreq}")
    pair = _pair(args.buckling) if args.buckling else None
    omega = _omega(args.spin) if args.spin else None
    sid = read_sid(args.sid)
    if pair is not None:
        missing = [n for n in pair if n not in sid.node_names]
        if missing:
            raise FembsError(f"--buckling: {args.sid} has no node {missing[0]!r}; its nodes are "
                             f"{list(sid.node_names)}")
    prov = dict(sid.provenance)
    coupling = args.coupling or prov.get("coupling", "rbe2")
    frame = args.frame or prov.get("frame", "free")
    mesh = read_mesh(args.mesh, prov.get("units", "m-kg-s"))  # the units fembs reduce read it in
    _warn_other_mesh(args.mesh, args.sid, prov)
    order = int(prov["element_order"]) if prov.get("element_order", "").isdigit() else None
    fe = build_fe_model(mesh, args.material, order)
    if args.material is None and "materials" in prov and len(fe.materials) == 1:
        stored = prov["materials"]
        if not stored.startswith(fe.materials[0].name + ":"):
            raise FembsError(f"{args.sid}: reduced with material '{stored}', the mesh says "
                             f"{fe.materials[0].name!r}; give --material")
    kinds = mode_kinds(sid)
    # frequency-response modes are Ritz vectors, not eigenmodes: only the eigenmodes' band is compared
    rep = eigen_band(compare_sid(fe, sid, frame=frame, coupling=coupling), kinds)
    print(f"fembs validate: {args.mesh} vs {args.sid} (frame {frame}, coupling {coupling})")
    n_frm = kinds.count("frm")
    if n_frm:
        print(f"({n_frm} frequency-response modes in the SID: not in the frequency table, "
              "but in the static deflections)")
    print(rep.table())
    ok = bool(np.all(np.abs(rep.frequency_error) <= args.rtol))
    print(f"eigenfrequencies within {args.rtol:g}: {'yes' if ok else 'NO'}")
    if pair is not None or omega is not None:
        from fembs_py.geometric.validate import geometric_check_fe

        chk = geometric_check_fe(fe, sid, frame=frame, coupling=coupling, pair=pair, omega=omega,
                                 nfreq=args.nfreq)
        print(chk.table())
    return 0 if ok else 1
