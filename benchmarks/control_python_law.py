"""Cost of a ``type = "python"`` force law per call, and per run against the same PD law as a
``pid`` element (rigid arm of tests/flexsim/control, gen-alpha, tolerance 1e-7, 3 s).

    python benchmarks/control_python_law.py

Prints: microseconds per call (best of 7 repeats) of the element (signals read + call + checks + force added)
for both elements at one state, and the CPU time of the whole runs with the number of calls.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "flexsim" / "control"))

from control_helpers import arm_model  # noqa: E402

PD = '''
def pd(t, values):
    theta, omega = values
    return 50.0 * (1.0 - theta) - 10.0 * omega
'''
PY = """
[forces.law]
type = "python"
function = "controller:pd"
inputs = ["joints.motor.position", "joints.motor.velocity"]
joint = "motor"
"""
PID = """
[forces.law]
type = "pid"
joint = "motor"
setpoint = { type = "constant", value = 1.0 }
kp = 50.0
kd = 10.0
"""


def main() -> None:
    from flexsim.build import build_system
    from flexsim.model import load_model
    from flexsim.simulate import simulate

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "controller.py").write_text(PD)
        for label, text in (("python", PY), ("pid", PID)):
            spec = load_model(arm_model(tmp, text, name=f"{label}.toml"))
            system = build_system(spec)
            law = system.forces[0]
            c, u = system.initial_config(), system.initial_velocity()
            system.warm_up()  # numba kernels loaded before the clock starts
            n, best = 4000, float("inf")
            for _ in range(7):  # best of 7: the machine is shared, the minimum is the cost
                t0 = time.perf_counter()
                for _ in range(n):
                    ev = system.evaluate(0.1, c, u)
                    ev.f = None
                    law.apply(ev)
                best = min(best, (time.perf_counter() - t0) / n * 1e6)
            per_call = best
            system = build_system(spec)
            cpu = time.process_time()
            stats = simulate(system, spec.simulation)
            cpu = time.process_time() - cpu
            calls = getattr(system.forces[0], "calls", None)
            print(f"{label:7s} {per_call:6.1f} us per evaluation of the element (fresh Evaluation "
                  f"included); run {cpu:.2f} s CPU, {stats.steps} steps"
                  + (f", {calls} calls" if calls is not None else ""))


if __name__ == "__main__":
    main()
