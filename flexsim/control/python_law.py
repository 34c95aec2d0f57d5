"""``type = "python"``: a force law written as a Python function.

``function = "module:name"`` names a callable: ``module`` is a file ``module.py`` beside the
model file or else an importable module; ``name`` an attribute of it, a function or an
object with ``__call__``, or a class, instantiated without arguments once per built system
(so each run starts from a fresh object). It is called as ``name(t, values)`` with ``t`` [s]
and ``values`` a 1-D float array of the declared ``inputs`` signals, in that order, and
returns

- on a joint (``joint = ...``): the generalized force on the joint's first coordinate
  [N m on a revolute, N on a prismatic joint], a number (or an array of one);
- on a body frame (``body``, ``frame``, ``kind = "force" | "torque"``, ``resolved_in``):
  the force [N] or torque [N m] vector, 3 components, in world or frame axes.

The callable is evaluated wherever the mechanics is evaluated: every Newton iterate, every
finite-difference column of the Jacobian, every Runge-Kutta stage, the consistent start. It
must therefore be a function of ``(t, values)`` (plus memory that changes only between
steps). An object that keeps memory updates it in an optional method ``accept(t, values)``,
called once after every accepted step (and at t = 0) with the accepted state's inputs.

Failures stop the run (:class:`flexsim.errors.SimulationError`, run status "failed", results
up to the last sample kept), the message names the element, the time and the cause: an
exception inside the function, a result that is not a number / 3-vector, a non-finite result.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path

import numpy as np

from flexsim.errors import FlexsimError, SimulationError
from flexsim.mbs.forces import ForceElement, _check_joint_coordinate

from .inputs import InputReader


def load_callable(text: str, base_dir: Path | None):
    """The object named ``"module:name"`` (module beside ``base_dir`` first, then importable).

    Raises
    ------
    FlexsimError
        The text is not ``module:name``, the module cannot be found or fails to import, it has
        no attribute ``name``, or that attribute is not callable.
    """
    if not isinstance(text, str) or text.count(":") != 1 or not all(text.split(":")):
        raise FlexsimError(f"expected 'module:name' (e.g. 'controller:pd'), got {text!r}")
    mod_name, attr = text.split(":")
    local = None if base_dir is None else Path(base_dir) / (mod_name.replace(".", "/") + ".py")
    try:
        if local is not None and local.is_file():
            key = f"flexsim_user_{abs(hash(str(local.resolve())))}_{mod_name.replace('.', '_')}"
            spec = importlib.util.spec_from_file_location(key, local)
            module = importlib.util.module_from_spec(spec)
            sys.modules[key] = module
            try:
                spec.loader.exec_module(module)
            except BaseException:
                sys.modules.pop(key, None)
                raise
        else:
            module = importlib.import_module(mod_name)
    except ModuleNotFoundError as exc:
        where = f" (no {local.name} beside the model file, and not importable)" if local else ""
        raise FlexsimError(f"cannot find module {mod_name!r}{where}: {exc}") from None
    except Exception as exc:  # the user's module fails while it is imported
        raise FlexsimError(f"importing module {mod_name!r} failed: {type(exc).__name__}: {exc}") from None
    if not hasattr(module, attr):
        public = sorted(k for k in vars(module) if not k.startswith("_") and callable(getattr(module, k)))
        from flexsim.model.fields import did_you_mean

        raise FlexsimError(f"module {mod_name!r} has no {attr!r}{did_you_mean(attr, public)} "
                           f"(callables in it: {', '.join(public) or 'none'})")
    obj = getattr(module, attr)
    if not callable(obj):
        raise FlexsimError(f"{text!r} is a {type(obj).__name__}, not a function or callable object")
    return obj


class PythonLaw(ForceElement):
    """A force law ``function(t, values)`` (module docstring).

    Parameters
    ----------
    name
        Element name.
    function
        The callable (a class is instantiated here, without arguments).
    path
        Its ``module:name`` text (for messages).
    inputs
        SignalSpecs of ``values``.
    joint
        Joint name (generalized force on its first coordinate), or None with ``body``.
    body, frame, kind, resolved_in
        Body-frame target: kind ``"force"`` [N] or ``"torque"`` [N m], ``"world"`` or
        ``"body"`` axes.
    """

    kind_name = "python"

    def __init__(self, name, function, path, inputs, joint=None, body=None, frame="origin",
                 kind="force", resolved_in="world"):
        self.name, self.path = name, path
        if isinstance(function, type):
            try:
                function = function()
            except Exception as exc:
                raise FlexsimError(f"python force {name!r}: creating {path!r} failed: "
                                   f"{type(exc).__name__}: {exc}") from None
        self.fn = function
        self._accept = getattr(function, "accept", None)
        #: whether System.accept must call :meth:`accepted` (the object has an accept method)
        self.wants_accept = callable(self._accept)
        self.reader = InputReader(inputs)
        self.input_joints = self.reader.joints
        self.uses_lambda = self.reader.uses_lambda
        if joint is not None:
            self.joint = joint
        else:
            self.ref = (body, frame)
            self.kind, self.resolved_in = kind, resolved_in
        self.calls = 0

    def resolve(self, system):
        if hasattr(self, "joint"):
            _check_joint_coordinate(self, system)
        self.reader.resolve(system)

    def _fail(self, t, cause):
        return SimulationError(f"python force {self.name!r} ({self.path}): {cause}", t)

    def _call(self, ev) -> np.ndarray:
        values = self.reader.values(ev)
        self.calls += 1
        try:
            out = self.fn(ev.t, values)
        except Exception as exc:
            raise self._fail(ev.t, f"the function raised {type(exc).__name__}: {exc}") from exc
        want = 1 if hasattr(self, "joint") else 3
        try:
            arr = np.asarray(out, dtype=float)
        except (TypeError, ValueError):
            raise self._fail(ev.t, f"returned {type(out).__name__} {out!r:.60}; expected "
                             + ("a number" if want == 1 else "a 3-vector")) from None
        if arr.size != want or arr.ndim > 1:
            raise self._fail(ev.t, f"returned shape {arr.shape}; expected "
                             + ("a number (shape () or (1,))" if want == 1 else "(3,)"))
        if not np.all(np.isfinite(arr)):
            raise self._fail(ev.t, f"returned a non-finite value {arr.ravel().tolist()}")
        return arr.reshape(want)

    def apply(self, ev):
        val = self._call(ev)
        if hasattr(self, "joint"):
            ev.add_joint_force(self.joint, float(val[0]))
            return val
        k = ev.frame(self.ref)
        vec = val if self.resolved_in == "world" else k.direction(val, False)[0]
        if self.kind == "force":
            ev.add_point_force(k, vec)
        else:
            ev.add_torque(k, vec)
        return np.array(vec, dtype=float)

    def accepted(self, ev) -> None:
        """An accepted state: the object's ``accept(t, values)``, if it has one."""
        if self._accept is not None:
            try:
                self._accept(ev.t, self.reader.values(ev))
            except Exception as exc:
                raise self._fail(ev.t, f"its accept() raised {type(exc).__name__}: {exc}") from exc
