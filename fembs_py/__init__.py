"""fembs_py: an open FE-to-SID preprocessor.

Builds solid-tetrahedron FE models, reduces them (Craig-Bampton, frequency-response
modes, geometric stiffness) and writes SID flexible-body files. Heavy dependencies
(gmsh, scikit-fem) are imported only inside the functions that need them, so
``import fembs_py.sid`` stays light.

Entry points (imported lazily)::

    result = fembs_py.reduce("rod.msh", modes=6, frame="big_end")   # fembs reduce, no file
    result.sid, result.validation
    fembs_py.write_sid("rod.sid.h5", result.sid)
    fembs_py.reduce_many(["a.msh", "b.msh"], modes=6, workers=2)   # as tasks, SIDs written
    sid = fembs_py.read_sid("rod.sid.h5"); fembs_py.check_sid(sid).ok
"""

__version__ = "0.1.0"

__all__ = ["reduce", "reduce_many", "read_sid", "write_sid", "check_sid", "__version__"]


def __getattr__(name):
    if name in ("reduce", "reduce_many", "read_sid", "write_sid", "check_sid"):
        from fembs_py import api

        return getattr(api, name)
    raise AttributeError(f"module 'fembs_py' has no attribute {name!r}")
