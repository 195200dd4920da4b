"""Segment parameters from published anthropometric tables, scaled by body height and mass.

Sources (see ``REFERENCES.md`` of the project notes):

* de Leva P. (1996) Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters.
  J. Biomech. 29(9):1223-1230 -- mass fractions, centre-of-mass positions and radii of gyration.
* Drillis R. & Contini R. (1966), as tabulated in Winter D.A., Biomechanics and Motor Control of
  Human Movement -- segment lengths as fractions of body height (approximate).
* Buchholz B., Armstrong T.J., Goldstein S.A. (1992) Anthropometric data for describing the
  kinematics of the human hand. Ergonomics 35(3):261-273 -- phalanx lengths (approximate).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

# segment: (mass %, COM % from proximal, r_sagittal %, r_frontal %, r_longitudinal %)
DE_LEVA_MALE = {
    "head": (6.94, 50.02, 30.3, 31.5, 26.1),
    "trunk": (43.46, 51.38, 32.8, 30.6, 16.9),
    "upper_arm": (2.71, 57.72, 28.5, 26.9, 15.8),
    "forearm": (1.62, 45.74, 27.6, 26.5, 12.1),
    "hand": (0.61, 79.00, 62.8, 51.3, 40.1),
    "thigh": (14.16, 40.95, 32.9, 32.9, 14.9),
    "shank": (4.33, 44.59, 25.5, 24.9, 10.3),
    "foot": (1.37, 44.15, 25.7, 24.5, 12.4),
}
# Female mass and COM values of the same table; radii of gyration are the male ones (as quoted).
DE_LEVA_FEMALE = {
    "head": (6.68, 48.41, 30.3, 31.5, 26.1),
    "trunk": (42.57, 49.64, 32.8, 30.6, 16.9),
    "upper_arm": (2.55, 57.54, 28.5, 26.9, 15.8),
    "forearm": (1.38, 45.59, 27.6, 26.5, 12.1),
    "hand": (0.56, 74.74, 62.8, 51.3, 40.1),
    "thigh": (14.78, 36.12, 32.9, 32.9, 14.9),
    "shank": (4.81, 44.16, 25.5, 24.9, 10.3),
    "foot": (1.29, 40.14, 25.7, 24.5, 12.4),
}
# Segment lengths as fractions of body height (Drillis & Contini; approx.).
LENGTH_FRACTION = {
    "upper_arm": 0.186, "forearm": 0.146, "hand": 0.108, "thigh": 0.245, "shank": 0.246,
    "foot": 0.152, "ankle_height": 0.039, "hip_height": 0.530, "shoulder_height": 0.818,
    "shoulder_width": 0.259,
}
# Phalanx lengths as fractions of hand length (Buchholz et al. 1992; approx.).
PHALANX_FRACTION = {
    "thumb": (0.251, 0.196, None, 0.158),
    "index": (0.374, 0.265, 0.143, 0.097),
    "middle": (0.373, 0.277, 0.170, 0.108),
    "ring": (0.336, 0.259, 0.165, 0.107),
    "little": (0.295, 0.206, 0.117, 0.093),
}
FINGER_DENSITY = 1100.0  # kg/m^3, about 1.1 g/cm^3


@dataclass(frozen=True)
class Segment:
    """One segment: length (m), mass (kg), COM distance from the proximal end (m), and principal
    moments of inertia about the COM (kg m^2) about the longitudinal, sagittal (medio-lateral)
    and frontal (antero-posterior) axes."""

    name: str
    length: float
    mass: float
    com: float
    inertia_long: float
    inertia_sagittal: float
    inertia_frontal: float


def _check_body(height: float, mass: float, sex: str) -> None:
    if not (np.isfinite(height) and 0.5 <= height <= 2.5):
        raise InputError("height", height, "body height must be between 0.5 and 2.5 m")
    if not (np.isfinite(mass) and 10.0 <= mass <= 300.0):
        raise InputError("mass", mass, "body mass must be between 10 and 300 kg")
    if sex not in ("male", "female"):
        raise InputError("sex", sex, "must be 'male' or 'female'")


def segment(name: str, height: float = 1.75, mass: float = 70.0, sex: str = "male",
            length: float | None = None, inertia_length: float | None = None) -> Segment:
    """de Leva segment ``name`` for a body of ``height`` m and ``mass`` kg.

    ``length`` overrides the Drillis-Contini length; ``inertia_length`` is the landmark length de
    Leva's percentages refer to when it differs from the modelled segment (the hand: de Leva's
    wrist-to-MET3 length, while the model's hand reaches to the fingertip).
    """
    _check_body(height, mass, sex)
    table = DE_LEVA_MALE if sex == "male" else DE_LEVA_FEMALE
    if name not in table:
        raise InputError("segment", name, f"unknown; choose from {sorted(table)}")
    mass_pct, com_pct, r_sag, r_front, r_long = table[name]
    seg_len = length if length is not None else LENGTH_FRACTION[name] * height
    ref_len = inertia_length if inertia_length is not None else seg_len
    seg_mass = mass * mass_pct / 100.0
    return Segment(
        name=name,
        length=seg_len,
        mass=seg_mass,
        com=ref_len * com_pct / 100.0,
        inertia_long=seg_mass * (ref_len * r_long / 100.0) ** 2,
        inertia_sagittal=seg_mass * (ref_len * r_sag / 100.0) ** 2,
        inertia_frontal=seg_mass * (ref_len * r_front / 100.0) ** 2,
    )


def hand_met3_length(hand_length: float) -> float:
    """de Leva's hand landmark (wrist to 3rd metacarpal head) from the wrist-to-fingertip length:
    the hand minus the middle finger's three phalanges (Buchholz). For 1.75 m this gives 8.4 cm,
    within 3 % of de Leva's 8.62 cm at 1.741 m."""
    _, proximal, middle, distal = PHALANX_FRACTION["middle"]
    return hand_length * (1.0 - proximal - middle - distal)
