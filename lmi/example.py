"""The shipped example map: a synthetic stand-in for the robot's regressed map (H.12).

Generated from a fixed seed so the JSON in ``lmi/data`` can be re-made and checked:
``python -m lmi.example [--write]``. It has the structure of App. H.2.3:
xi = (x_d^+ deviation (21 states), v = u(k-1) (2), d = w(k-1) (1)), 24 states,
u = (alpha^1, alpha^2) of (H.6)-(H.7) in rad, w = ground-height change in m,
y = eta - eta* of (H.10) in rad/s. The physical block is a stable map (spectral
radius 0.92, as a walking gait's Poincare map) with two lightly damped pairs (speed
and torso pitch) and faster real modes, written in a mixed rad / rad/s basis by a
random well-conditioned change of coordinates. Its numbers are invented: it is an
example for the tools, not a model of MABEL.
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np

from .cli import add_json_argument, emit_json, make_parser, run_cli, write_json

EXAMPLE_SEED = 20110513
N_PHYSICAL = 21
LAMBDA_M = 0.05          # w uniform in [-5 cm, 5 cm] (the H.4 terrain has 1.5-5 cm steps)
THETA_DOT, QT_DOT = 12, 14  # indices of theta_dot^+ and q_Tor_dot^+ in x_d^+


def _rotation(radius: float, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return radius * np.array([[c, -s], [s, c]])


def make_example_system(seed: int = EXAMPLE_SEED) -> dict:
    """The example linear-map dict (the format of :mod:`lmi.system`)."""
    rng = np.random.default_rng(seed)
    nx = N_PHYSICAL
    blocks = [_rotation(0.92, 0.45), _rotation(0.80, 1.1), _rotation(0.65, 2.0)]
    blocks += [np.array([[x]]) for x in rng.uniform(-0.5, 0.6, size=nx - 6)]
    modal = np.zeros((nx, nx))
    i = 0
    for blk in blocks:
        k = blk.shape[0]
        modal[i:i + k, i:i + k] = blk
        i += k
    # Angles (first 10) in rad and velocities in rad/s have different sizes; the
    # coordinate change mixes modes the way a regressed map in physical units does.
    orth, _ = np.linalg.qr(rng.normal(size=(nx, nx)))
    units = np.diag(np.concatenate([rng.uniform(0.5, 2.0, 10), rng.uniform(1.0, 4.0, nx - 10)]))
    T = units @ orth
    A11 = T @ modal @ np.linalg.inv(T)
    B1 = 1.5 * rng.normal(size=(nx, 2))       # state change per rad of alpha^1, alpha^2
    Bw1 = 4.0 * rng.normal(size=(nx, 1))      # state change per m of ground height
    A12 = 0.3 * rng.normal(size=(nx, 2))      # effect of last step's u (v(k))
    A13 = 1.0 * rng.normal(size=(nx, 1))      # effect of last step's height (d(k))
    n = nx + 3
    A = np.zeros((n, n))
    A[:nx, :nx], A[:nx, nx:nx + 2], A[:nx, nx + 2:] = A11, A12, A13
    B = np.zeros((n, 2))
    B[:nx], B[nx:nx + 2] = B1, np.eye(2)      # v(k+1) = u(k)
    Bw = np.zeros((n, 1))
    Bw[:nx], Bw[nx + 2, 0] = Bw1, 1.0         # d(k+1) = w(k)
    C = np.zeros((1, n))
    C[0, THETA_DOT], C[0, QT_DOT] = 1.0, 0.5  # eta = theta_dot + q_Tor_dot / 2 (H.10)
    labels = [f"xd_{j:02d}" for j in range(nx)]
    labels[THETA_DOT], labels[QT_DOT] = "theta_dot", "qTor_dot"
    labels += ["v_alpha1", "v_alpha2", "d"]
    return {
        "description": "synthetic 24-state example of the App. H map (H.12); seed "
                       f"{seed}; u in rad, w in m, y in rad/s",
        "A": A.tolist(), "B": B.tolist(), "Bw": Bw.tolist(), "C": C.tolist(),
        "lambda": LAMBDA_M, "state_labels": labels,
    }


def main(argv: list[str] | None = None) -> int:
    ap = make_parser("python -m lmi.example", "Print or (re)write the shipped example linear map.")
    ap.add_argument("--write", action="store_true", help="write lmi/data/example_system.json")
    add_json_argument(ap)

    def body(args) -> int:
        example = make_example_system()
        if args.write:
            write_json(os.path.join(os.path.dirname(__file__), "data", "example_system.json"),
                       example)
        if args.json is not None:
            emit_json(example, args.json)
        elif not args.write:  # printing the map is what the command does by default
            emit_json(example, "-")
        return 0

    return run_cli(ap, body, argv)


if __name__ == "__main__":
    sys.exit(main())
