"""pyBasin peer for ``phasejax bench``: the driven damped pendulum (pyBasin's "pendulum case 1").

Runs the basin-stability library pyBasin (0.2.x, in its own interpreter) on

    d theta/dt = omega,   d omega/dt = -alpha*omega + T - K*sin(theta),
    alpha = 0.1, T = 0.5, K = 1.0,

with initial conditions uniform in theta in [-pi + asin(T/K), pi + asin(T/K)],
omega in [-10, 10]. The pipeline mirrors pyBasin's own case study: JaxSolver
(diffrax Dopri5, t in (0, 1000), 1000 saved points, rtol=1e-8, atol=1e-6, no
result cache), the JAX feature "log_delta" of omega after t = 950, and a
1-nearest-neighbour classifier trained on the templates [0.5, 0] -> "FP" and
[2.7, 0] -> "LC". Everything runs on the CPU.

Usage:  python scripts/pybasin_pendulum.py --n N [--seed S]

Prints one JSON object on stdout (all logging goes to stderr):
{"peer", "version", "n", "wall_s", "peak_rss_mb", "basin_stability", "python"}.
``wall_s`` covers ``BasinStabilityEstimator.run()`` (sampling, integration
including JIT compilation, features, classification), not object construction.
"""

import argparse
import json
import os
import platform
import sys
import time

os.environ["CUDA_VISIBLE_DEVICES"] = ""
os.environ["JAX_PLATFORMS"] = "cpu"

# pyBasin's logger writes to whatever sys.stdout is at import time; keep the
# real stdout for the JSON result only.
_stdout = sys.stdout
sys.stdout = sys.stderr

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import pybasin  # noqa: E402
from importlib.metadata import version  # noqa: E402
from pybasin import BasinStabilityEstimator, set_seed  # noqa: E402
from pybasin.feature_extractors.jax import JaxFeatureExtractor  # noqa: E402
from pybasin.sampler import UniformRandomSampler  # noqa: E402
from pybasin.solvers import JaxODESystem, JaxSolver  # noqa: E402
from pybasin.template_integrator import TemplateIntegrator  # noqa: E402
from sklearn.neighbors import KNeighborsClassifier  # noqa: E402

PARAMS = {"alpha": 0.1, "T": 0.5, "K": 1.0}


class Pendulum(JaxODESystem):
    """Driven damped pendulum; ``p`` is [alpha, T, K] in PARAMS order."""

    def ode(self, t, y, p):
        alpha, torque, k = p[0], p[1], p[2]
        return jnp.array([y[1], -alpha * y[1] + torque - k * jnp.sin(y[0])])

    def get_str(self):
        return "pendulum: theta' = omega, omega' = -alpha*omega + T - K*sin(theta)"


def peak_rss_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0  # kB -> MiB
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, required=True, help="number of initial conditions")
    ap.add_argument("--seed", type=int, default=0, help="seed for the sampler (torch RNG)")
    args = ap.parse_args()

    # UniformRandomSampler draws from torch's global RNG; set_seed seeds torch/numpy/random.
    set_seed(args.seed)

    shift = float(np.arcsin(PARAMS["T"] / PARAMS["K"]))
    bse = BasinStabilityEstimator(
        n=args.n,
        ode_system=Pendulum(PARAMS),
        sampler=UniformRandomSampler(
            min_limits=[-np.pi + shift, -10.0], max_limits=[np.pi + shift, 10.0], device="cpu"
        ),
        solver=JaxSolver(
            t_span=(0, 1000), t_steps=1000, device="cpu", rtol=1e-8, atol=1e-6, cache_dir=None
        ),
        feature_extractor=JaxFeatureExtractor(
            time_steady=950.0,
            features=None,
            features_per_state={1: {"log_delta": None}},
            normalize=False,
            device="cpu",
        ),
        predictor=KNeighborsClassifier(n_neighbors=1),
        template_integrator=TemplateIntegrator(
            template_y0=[[0.5, 0.0], [2.7, 0.0]], labels=["FP", "LC"], ode_params=PARAMS
        ),
        feature_selector=None,  # one hand-picked feature: nothing to filter
    )

    t0 = time.perf_counter()
    result = bse.run()
    wall_s = time.perf_counter() - t0

    out = {
        "peer": "pybasin",
        "version": getattr(pybasin, "__version__", None) or version("pybasin"),
        "n": int(result["n_samples"]),
        "wall_s": wall_s,
        "peak_rss_mb": peak_rss_mb(),
        "basin_stability": {str(k): float(v) for k, v in result["basin_stability"].items()},
        "python": platform.python_version(),
    }
    _stdout.write(json.dumps(out) + "\n")
    _stdout.flush()


if __name__ == "__main__":
    main()
