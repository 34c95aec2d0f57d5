"""One-cylinder engine with an FE piston rod: the gas force curve over crank angle and fig. 22.

    python examples/engine/engine.py [-o results.h5] [--t-end T]   # run + fig. 22
    python examples/engine/engine.py --write-table                 # regenerate [forces.gas]

The model file is complete: its ``[forces.gas]`` is a ``joint_force`` on the piston's
prismatic joint over the crank angle, a table of :class:`GasCurve` at 1 deg steps over one
cycle (4 pi) that ``--write-table`` writes. The crank joint angle is 2 pi at the firing top
dead centre, so the table's wrap-around (0 = 4 pi) falls in the gas exchange, where the force
is zero and flat.

Gas force (simplified four-stroke cycle, SI units)
--------------------------------------------------
Crank angle phi [rad] (TDC: crank along +x, piston farthest out; firing TDC at phi = 2 pi mod
4 pi), cycle angle alpha = phi - 2 pi wrapped to [-2 pi, 2 pi): compression -pi..0, expansion 0..pi,
exhaust and intake outside. Piston travel from TDC
``s = r (1 - cos phi) + l (1 - sqrt(1 - (r/l)^2 sin^2 phi))``, cylinder volume
``V = V_c + A s`` with ``V_c = 2 r A / (eps - 1)`` (compression ratio eps).

- compression and expansion (|alpha| <= pi): polytropic ``p0 (V_bdc / V)^kappa``;
- gas exchange (|alpha| > pi): ambient ``p0``;
- combustion: ``+ p_max exp(-((alpha - alpha_c) / w)^2)`` (a Gaussian heat-release bump).

The force on the piston is ``-(p - p0) A`` along the cylinder axis x (towards the crank).
The polytropic part alone does no net work over a cycle; the combustion bump does about
``p_max A r (1 + r/l) alpha_c w sqrt(pi)`` (246 J with the values below) per cycle.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
MODEL = HERE / "model.toml"
#: Crank joint angle [rad] of the firing top dead centre (mod 4 pi).
FIRING = 2.0 * math.pi
#: Table step [deg] of [forces.gas].
TABLE_STEP_DEG = 1.0


@dataclass(frozen=True)
class GasCurve:
    """Cylinder pressure over crank angle (module docstring).

    Attributes
    ----------
    crank_radius, rod_length
        r and l [m] (from the model: crank frame ``pin``, SID bore distance).
    bore
        Cylinder diameter [m].
    compression_ratio
        eps [-].
    kappa
        Polytropic exponent [-].
    p_ambient, p_combustion
        p0 and the combustion peak p_max [Pa].
    angle_peak, width
        alpha_c and w [rad] of the combustion bump.
    """

    crank_radius: float = 0.06
    rod_length: float = 0.25
    bore: float = 0.09
    compression_ratio: float = 9.0
    kappa: float = 1.32
    p_ambient: float = 1.0e5
    p_combustion: float = 40.0e5
    angle_peak: float = math.radians(12.0)
    width: float = math.radians(20.0)

    @property
    def area(self) -> float:
        """Piston area [m^2]."""
        return math.pi * self.bore**2 / 4.0

    def travel(self, phi):
        """Piston travel from TDC [m] at crank angle phi [rad]."""
        r, lam = self.crank_radius, self.crank_radius / self.rod_length
        return r * (1.0 - np.cos(phi)) + self.rod_length * (1.0 - np.sqrt(1.0 - (lam * np.sin(phi)) ** 2))

    def pressure(self, phi):
        """Absolute cylinder pressure [Pa] at crank joint angle phi [rad] (firing TDC at 2 pi mod 4 pi)."""
        alpha = np.mod(np.asarray(phi, dtype=float) - FIRING + 2.0 * np.pi, 4.0 * np.pi) - 2.0 * np.pi
        a = self.area
        vc = 2.0 * self.crank_radius * a / (self.compression_ratio - 1.0)
        v_bdc = vc + 2.0 * self.crank_radius * a
        v = vc + a * self.travel(phi)
        p = np.where(np.abs(alpha) <= np.pi, self.p_ambient * (v_bdc / v) ** self.kappa, self.p_ambient)
        return p + self.p_combustion * np.exp(-(((alpha - self.angle_peak) / self.width) ** 2))

    def force(self, phi):
        """Gas force on the piston along the cylinder axis [N] (negative: towards the crank)."""
        return -(self.pressure(phi) - self.p_ambient) * self.area

    def work_per_cycle(self, n: int = 20001) -> float:
        """Net work [J] of the gas on the piston over one cycle (trapezoidal over 4 pi)."""
        phi = np.linspace(-2.0 * np.pi, 2.0 * np.pi, n)
        s = self.travel(phi)
        f = self.force(phi)
        return float(-np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(s)))


def curve_of(spec) -> GasCurve:
    """The gas curve with the crank radius and rod length of a loaded model."""
    r = float(spec.bodies["crank"].frames["pin"].position[0])
    sid = spec.bodies["rod"].sid
    l = float(np.linalg.norm(sid.node("small_end").origin.m0.ravel() - sid.node("big_end").origin.m0.ravel()))
    return GasCurve(crank_radius=r, rod_length=l)


def gas_table(curve: GasCurve, step_deg: float = TABLE_STEP_DEG) -> tuple[np.ndarray, np.ndarray]:
    """Crank angles [rad] over one cycle [0, 4 pi] and the gas force [N] there."""
    n = int(round(720.0 / step_deg))
    phi = np.linspace(0.0, 4.0 * np.pi, n + 1)
    return phi, np.asarray(curve.force(phi), dtype=float)


def gas_table_toml(curve: GasCurve, step_deg: float = TABLE_STEP_DEG) -> str:
    """The ``[forces.gas]`` section of the model file for ``curve``."""
    phi, force = gas_table(curve, step_deg)

    def rows(values, fmt):
        items = [fmt.format(v) for v in values]
        return ",\n".join("    " + ", ".join(items[i:i + 8]) for i in range(0, len(items), 8))

    return ("[forces.gas]                     # generated by engine.py --write-table (GasCurve defaults)\n"
            'type = "joint_force"\njoint = "cylinder"               # N on the piston coordinate (+x)\n'
            'argument = "crank"\nperiod = 12.566370614359172      # 4 pi: one four-stroke cycle\n'
            'function = { type = "table", time = [\n' + rows(phi, "{:.9f}") + "\n  ], value = [\n"
            + rows(force, "{:.6g}") + "\n  ] }\n")


def write_table(model: Path = MODEL) -> Path:
    """Replace the ``[forces.gas]`` section of the model file with a fresh table."""
    import flexsim

    text = Path(model).read_text()
    curve = curve_of(flexsim.load(model).spec)
    new, n = re.subn(r"\[forces\.gas\].*?\] \}\n", lambda m: gas_table_toml(curve), text, count=1,
                     flags=re.S)
    if n != 1:
        raise ValueError(f"{model}: no [forces.gas] table to replace")
    tmp = Path(model).with_suffix(".toml.tmp")
    tmp.write_text(new)
    tmp.replace(model)
    return Path(model)


def plot_fig22(results_path: Path) -> Path:
    """Gas force, crank speed and the three modal amplitudes over time (paper fig. 22)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import flexsim

    res = flexsim.read_results(results_path)
    t = res.time
    q = res.body("rod").q
    fig, ax = plt.subplots(5, 1, sharex=True, figsize=(7, 9))
    ax[0].plot(t, -res.signal("forces.gas.force") / 1e3)
    ax[0].set_ylabel("gas force [kN]")
    ax[1].plot(t, res.signal("joints.crank.velocity"))
    ax[1].set_ylabel("crank speed [rad/s]")
    for k in range(3):
        ax[2 + k].plot(t, q[:, k])
        ax[2 + k].set_ylabel(f"q{k + 1} [m kg^0.5]")
    ax[-1].set_xlabel("time [s]")
    fig.tight_layout()
    out = Path(results_path).with_suffix(".fig22.png")
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: list[str]) -> int:
    import flexsim

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--output", type=Path)
    p.add_argument("--t-end", type=float)
    p.add_argument("--write-table", action="store_true", help="regenerate [forces.gas] in model.toml")
    args = p.parse_args(argv)
    if args.write_table:
        sys.stdout.write(f"wrote {write_table()}\n")
        return 0
    from flexsim.api import default_results_path

    run = flexsim.load(MODEL).run(args.output or default_results_path(MODEL), t_end=args.t_end)
    sys.stdout.write(f"{run.status}: {run.message}; {run.stats.steps} steps, CPU {run.stats.cpu_time:.2f} s\n"
                     f"results {run.results_path}\nfigure  {plot_fig22(run.results_path)}\n")
    return 0 if run.ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
