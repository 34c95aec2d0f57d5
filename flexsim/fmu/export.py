"""``build_fmu(model, output)``: an FMI 2.0 co-simulation FMU of a model file.

The archive (built with pythonfmu, which provides the FMI C wrapper that hosts Python):

- ``binaries/<platform>/<id>.so|.dll``: pythonfmu's FMI 2.0 wrapper;
- ``resources/flexsim_slave.py``: the slave class (:mod:`flexsim.fmu.slave`);
- ``resources/model/<model>.toml``: the model, its SID and mesh files under
  ``resources/model/files/<body>/`` (paths rewritten), Python force-law modules that sit
  beside the model copied beside it;
- ``resources/flexsim_fmu.json``: inputs (defaults), outputs, parameters (start values),
  stop time and communication step;
- ``modelDescription.xml``: inputs (causality input), outputs (output), parameters
  (parameter, fixed: set before initialization), default experiment = the model's
  ``t_end`` and ``output_step``, ``canHandleVariableCommunicationStepSize = false``.
"""

from __future__ import annotations

import json
import logging
import os
import re
import shutil
import tempfile
import tomllib
from pathlib import Path

from flexsim.errors import FlexsimError, ModelFileError

log = logging.getLogger(__name__)

HERE = Path(__file__).parent


def _lookup(data: dict, key: str):
    node = data
    for part in key.split("."):
        node = node[part]
    return node


def pack_model(spec, target: Path) -> str:
    """Write the model and the files it reads into directory ``target``; returns the model
    file name. Relative paths in the copy point inside ``target``."""
    data = tomllib.loads(spec.text)
    files = target / "files"
    for name, body in spec.bodies.items():
        table = data["bodies"][name]
        sid = getattr(body, "sid_path", None)
        if sid is not None and "sid" in table:
            dest = files / name / Path(sid).name
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(sid, dest)
            table["sid"] = dest.relative_to(target).as_posix()
        for holder, mesh in ((table, getattr(body, "mesh", None)),
                             (table.get("shape", {}), getattr(getattr(body, "shape", None), "mesh", None))):
            if mesh is not None and isinstance(holder, dict) and "mesh" in holder:
                dest = files / name / Path(mesh).name
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(mesh, dest)
                holder["mesh"] = dest.relative_to(target).as_posix()
    base = Path(spec.path).parent
    for f in spec.forces.values():
        if f.type == "python":
            module = f.path.split(":")[0]
            local = base / (module.replace(".", "/") + ".py")
            if local.is_file():
                dest = target / local.relative_to(base)
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(local, dest)
            else:
                log.warning("python force %r: module %r is not beside the model and is not packed; "
                            "the FMU's host must be able to import it", f.name, module)
    from flexsim.model.toml_write import dumps_toml

    name = Path(spec.path).name
    (target / name).write_text(dumps_toml(data), encoding="utf-8")
    return name


def build_fmu(model_path, output) -> Path:
    """Build the FMU of ``model_path`` (with an ``[fmu]`` table) at ``output``.

    Raises
    ------
    ModelFileError
        The model is invalid or has no ``[fmu]`` table.
    FlexsimError
        pythonfmu is not installed, or building failed.
    """
    from flexsim.model.controls import input_functions
    from flexsim.model.loader import load_model

    spec = load_model(model_path)
    if spec.fmu is None:
        raise ModelFileError("the model has no [fmu] table; add one with outputs = [signals] "
                             "(docs/fmu.md)", spec.path, "fmu")
    from .runtime import check_integrator

    check_integrator(spec)
    try:
        from pythonfmu import FmuBuilder
    except ImportError:
        raise FlexsimError("building an FMU needs pythonfmu (pip install 'flexsim[fmu]' or "
                           "pip install pythonfmu)") from None
    output = Path(output)
    if output.suffix != ".fmu":
        raise FlexsimError(f"the FMU file must end in .fmu, got {output}")
    functions = input_functions(spec.forces)
    names = spec.fmu.inputs if spec.fmu.inputs is not None else tuple(sorted(functions))
    data = tomllib.loads(spec.text)
    model_name = re.sub(r"\W", "_", Path(spec.path).stem) or "model"
    if model_name[0].isdigit():
        model_name = "m_" + model_name
    meta = {
        "model_name": model_name,
        "inputs": {n: functions[n][0].default for n in names},
        "outputs": list(spec.fmu.outputs),
        "parameters": {k: float(_lookup(data, k)) for k in spec.fmu.parameters},
        "t_end": float(spec.simulation.t_end),
        "step": float(spec.simulation.output_step),
    }
    with tempfile.TemporaryDirectory(prefix="flexsim_fmu_") as tmp:
        tmp = Path(tmp)
        model_dir = tmp / "model"
        model_dir.mkdir()
        meta["model_file"] = pack_model(spec, model_dir)
        load_model(model_dir / meta["model_file"])  # the packed copy loads on its own
        (tmp / "flexsim_fmu.json").write_text(json.dumps(meta, indent=1), encoding="utf-8")
        script = tmp / "flexsim_slave.py"
        shutil.copy2(HERE / "slave.py", script)
        output.parent.mkdir(parents=True, exist_ok=True)
        part = output.with_name(f".{output.name}.part")
        try:
            FmuBuilder.build_FMU(script, dest=part.with_suffix(".fmu"),
                                 project_files=[model_dir, tmp / "flexsim_fmu.json"],
                                 canHandleVariableCommunicationStepSize=False)
            _add_initial_unknowns(part.with_suffix(".fmu"))
            os.replace(part.with_suffix(".fmu"), output)
        except Exception as exc:
            part.with_suffix(".fmu").unlink(missing_ok=True)
            raise FlexsimError(f"building the FMU failed: {type(exc).__name__}: {exc}") from None
    return output


def _add_initial_unknowns(fmu: Path) -> None:
    """List the outputs under ``ModelStructure/InitialUnknowns`` too (FMI 2.0 requires every
    output with initial = calculated there; pythonfmu 0.7 writes ``Outputs`` only)."""
    import zipfile

    with zipfile.ZipFile(fmu) as zin:
        entries = [(info, zin.read(info)) for info in zin.infolist()]
    out = []
    for info, blob in entries:
        if info.filename == "modelDescription.xml":
            xml = blob.decode("utf-8")
            m = re.search(r"<Outputs>(.*?)</Outputs>", xml, flags=re.S)
            if m and "<InitialUnknowns>" not in xml:
                xml = xml.replace(m.group(0), m.group(0) + "\n\t\t<InitialUnknowns>" + m.group(1)
                                  + "</InitialUnknowns>", 1)
            blob = xml.encode("utf-8")
        out.append((info, blob))
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zout:
        for info, blob in out:
            zout.writestr(info, blob)
