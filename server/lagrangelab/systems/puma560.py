"""The PUMA 560 (six revolute joints), as Peter Corke's Robotics Toolbox models it.

Standard DH, ``A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(α_i)``, with Corke's ``Puma560`` numbers
(``lagrangelab/data/puma560.json``, primary set ``standard_dh``): d = (d1, 0, d3, d4, 0, 0),
a = (0, a2, a3, 0, 0, 0), α = (π/2, 0, −π/2, π/2, −π/2, 0). Frame {i} sits at the distal end
of link i; base z up, gravity along −z. Each link has its mass ``m_i``, its centre of mass
``r_i = (rx_i, ry_i, rz_i)`` in frame {i}, and its inertia tensor about the COM in frame-{i}
axes (``Ixx_i … Ixz_i`` are the tensor's entries, as in Corke's toolbox). The motors add
their reflected inertia ``J_m G²`` to the diagonal of D (set ``Jm_i = 0`` to drop it).
Friction (viscous B, Coulomb Tc in the data file) is not part of D, C, g.

At q = 0 (Corke's ``qz``) the upper arm points along +x and the forearm straight up; at
``qr = (0, π/2, −π/2, 0, 0, 0)`` the whole arm stands vertical.
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources

import sympy as sp

from ..mechanics.kinematics import DH, Chain, Link, chain_bodies
from ..mechanics.results import Derivation
from ..mechanics.spec import Coordinate, Input, Parameter, SystemSpec
from ._common import gravity, length, mass
from .look import ChainLook

ORDER = 80
"""Place in the list of systems (the order of the course)."""

N_JOINTS = 6
INERTIA_KEYS = ("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz")
# Slider ranges of the joint torques (N m): about twice the gravity load of the
# outstretched arm (joint 2 carries up to 46 N m, joint 3 9 N m, the wrist 0.03 N m;
# the waist none, it turns about the vertical).
TORQUE_RANGE = (40.0, 100.0, 20.0, 2.0, 2.0, 2.0)


@cache
def data() -> dict:
    """The PUMA 560 parameter file shipped with the package (see its ``description``)."""
    text = resources.files("lagrangelab").joinpath("data/puma560.json").read_text("utf-8")
    return json.loads(text)


def puma_chain() -> Chain:
    """The six-link DH chain in the parameter symbols (d1, a2, …, Jm6, G6)."""
    q = sp.symbols("q1:7")
    d1, a2, a3, d3, d4 = sp.symbols("d1 a2 a3 d3 d4")
    z = sp.Integer(0)
    half_pi = sp.pi / 2  # exact, so cos α and sin α are 0 and ±1 and zeros cancel
    rows = (
        DH(d=d1, a=z, alpha=half_pi),
        DH(d=z, a=a2, alpha=z),
        DH(d=d3, a=a3, alpha=-half_pi),
        DH(d=d4, a=z, alpha=half_pi),
        DH(d=z, a=z, alpha=-half_pi),
        DH(d=z, a=z, alpha=z),
    )
    links = []
    for i, row in enumerate(rows, start=1):
        m, rx, ry, rz = sp.symbols(f"m{i} rx{i} ry{i} rz{i}")
        Ixx, Iyy, Izz, Ixy, Iyz, Ixz = sp.symbols([f"{k}{i}" for k in INERTIA_KEYS])
        Jm, G = sp.symbols(f"Jm{i} G{i}")
        inertia = sp.Matrix([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
        links.append(Link.of(row, "R", m, (rx, ry, rz), inertia, Jm * G**2, name=f"link{i}"))
    return Chain(q, tuple(links))


def _parameters() -> tuple[Parameter, ...]:
    dh = data()["standard_dh"]
    d, a = dh["d"], dh["a"]
    out = [
        length("d1", "d_1", d[0], "shoulder height: base to the joint-2 axis (DH d1)"),
        length("a2", "a_2", a[1], "upper-arm length (DH a2)"),
        length("a3", "a_3", a[2], "elbow offset (DH a3)"),
        length("d3", "d_3", d[2], "shoulder offset across the arm (DH d3)"),
        length("d4", "d_4", d[3], "forearm length to the wrist centre (DH d4)"),
    ]
    labels = ("x", "y", "z")
    for i in range(1, N_JOINTS + 1):
        k = i - 1
        m = dh["mass"][k]
        if m > 0:
            out.append(mass(f"m{i}", f"m_{i}", m, f"mass of link {i}"))
        else:  # Corke gives link 1 no mass (it only turns about its own axis): allow 0
            out.append(Parameter(f"m{i}", f"m_{i}", m, 0.0, 50.0, "kg", f"mass of link {i}"))
        for ax, v in zip(labels, dh["com_in_link_frame"][k], strict=True):
            out.append(
                Parameter(
                    f"r{ax}{i}",
                    f"r_{{{ax}{i}}}",
                    v,
                    -1.0,
                    1.0,
                    "m",
                    f"{ax} of the centre of mass of link {i} in frame {{{i}}}",
                )
            )
        vals = dh["inertia_about_com_in_link_frame_Ixx_Iyy_Izz_Ixy_Iyz_Ixz"][k]
        for key, v in zip(INERTIA_KEYS, vals, strict=True):
            # moments may be 0 in the data (a thin link); products are tensor entries of
            # either sign
            lo, hi = (0.0, 5.0) if key in ("Ixx", "Iyy", "Izz") else (-1.0, 1.0)
            what = "moment" if lo == 0.0 else "product (tensor entry)"
            out.append(
                Parameter(
                    f"{key}{i}",
                    f"I_{{{key[1:].lower()}{i}}}",
                    v,
                    lo,
                    hi,
                    "kg m^2",
                    f"inertia {what} {key} of link {i} about its COM",
                )
            )
        out.append(
            Parameter(
                f"Jm{i}",
                f"J_{{m{i}}}",
                dh["motor_inertia_Jm"][k],
                0.0,
                0.01,
                "kg m^2",
                f"rotor inertia of motor {i}",
            )
        )
        out.append(
            Parameter(
                f"G{i}",
                f"G_{i}",
                dh["gear_ratio_G"][k],
                -200.0,
                200.0,
                "",
                f"gear ratio of joint {i} (sign: motor direction)",
            )
        )
    out.append(gravity(dh["gravity"]))
    return tuple(out)


def spec() -> SystemSpec:
    chain = puma_chain()
    return SystemSpec(
        id="puma560",
        title="PUMA 560 (Corke's standard-DH model)",
        description="Six revolute joints: waist, shoulder, elbow and a spherical wrist; "
        "link-side joint torques τ1…τ6. Standard DH and inertial data of Corke's Robotics "
        "Toolbox (Armstrong, Khatib & Burdick 1986; Corke & Armstrong-Hélouvry 1994).",
        coordinates=tuple(
            Coordinate(f"q{i}", f"q_{i}", "rad", f"joint {i} angle (DH θ{i})")
            for i in range(1, N_JOINTS + 1)
        ),
        parameters=_parameters(),
        inputs=tuple(
            Input(
                f"tau{i}",
                rf"\tau_{i}",
                "N m",
                f"link-side torque of joint {i}",
                min=-TORQUE_RANGE[i - 1],
                max=TORQUE_RANGE[i - 1],
            )
            for i in range(1, N_JOINTS + 1)
        ),
        bodies=chain_bodies(chain),
        gravity=sp.Symbol("g"),
        up=(0.0, 0.0, 1.0),
        extra_mass_matrix=chain.armature_matrix(),
        chain=chain,
        source="Corke, Robotics Toolbox for Python, models/DH/Puma560.py; Armstrong, Khatib "
        "& Burdick (1986); Corke & Armstrong-Hélouvry (1994)",
        notes=(
            "The lecture's PUMA tables (Armstrong, Khatib & Burdick 1986, Tables A3–A5) use "
            "modified DH and another choice of link frames; their constants are kept in the "
            "data file (akb86_modified_dh, akb86_table_a3) for comparison, not used here.",
        ),
    )


def look(der: Derivation) -> ChainLook:
    """The generic drawing of the DH chain (links along d_i and a_i, a joint cylinder per
    axis) with an 8 cm flange and the tool a student drags by its first three joints."""
    return ChainLook(tool=0.08)
