"""The input forms of orientations, inertias and elements, each converted to the one SI form
that the model uses, with field-named errors and the warnings of physically odd input.

- An orientation is given as direction angles (`u, v, w`: the angles between each local axis
  and X, Y, Z), as the `matrix` whose rows are the local axes, or as `euler_deg` with a
  `sequence` (`mountopt.rotations` states the convention). All three give T, the rows of
  local axes in vehicle coordinates.
- An inertia is given as moments and products (`xx, yy, zz, xy, xz, yz`; the products enter
  the tensor negated) or as the `tensor` itself. Both give the moments and products.
- A torque rod gives its two ends and each end's bushing stiffness.

Each function returns its result and `(relative field path, message)` pairs.
"""

from __future__ import annotations

import numpy as np

from ..problem import Rod, inertia_tensor
from ..rotations import DEFAULT_SEQUENCE, euler_angles, rotation_matrix
from ..units import MM, N_PER_MM
from .models import InertiaIn, OrientationIn, RodIn

ORTHONORMAL_TOLERANCE = 0.02  # on |T T' - I|; allows angles rounded to about a degree
SYMMETRY_TOLERANCE = 1e-6  # of the largest entry, on |I - I'| of a given tensor
SHORTEST_ROD = 1.0  # mm: ends closer than this coincide

Problems = list[tuple[tuple, str]]

_DIRECTION_ANGLES = ("u", "v", "w")
_FORM_OF_KEY = {
    "u": "angles",
    "v": "angles",
    "w": "angles",
    "matrix": "matrix",
    "euler_deg": "euler",
    "sequence": "euler",
}
_FORMS = "u, v, w (direction angles), matrix (rows = the local axes) or euler_deg"


# --- orientation ---------------------------------------------------------------------------


def _nearest_rotation(raw: np.ndarray, axes: str) -> tuple[np.ndarray, str | None]:
    """The nearest rotation to `raw` (rows = local axes), or why `raw` is not one."""
    deviation = np.abs(raw @ raw.T - np.eye(3)).max()
    if deviation > ORTHONORMAL_TOLERANCE:
        return raw, (
            f"{axes} are not orthonormal (|T T' - I| = {deviation:.3g} > "
            f"{ORTHONORMAL_TOLERANCE}): not a rotation"
        )
    if np.linalg.det(raw) < 0:
        return raw, f"{axes} form a left-handed frame (det T = -1): w must be u x v"
    left, _, right = np.linalg.svd(raw)
    return left @ right, None


def orientation_form(orientation: OrientationIn) -> tuple[str | None, Problems]:
    """Which form an orientation block uses: "angles", "matrix" or "euler"."""
    given = [name for name in OrientationIn.model_fields if getattr(orientation, name) is not None]
    forms = {_FORM_OF_KEY[name] for name in given}
    if orientation.sequence is not None and orientation.euler_deg is None:
        return None, [(("sequence",), "goes with euler_deg, the Euler angles it orders")]
    if len(forms) != 1:
        found = ", ".join(given) if given else "nothing"
        return None, [((), f"give one form: {_FORMS} (with an optional sequence); got {found}")]
    form = forms.pop()
    if form == "angles":
        missing = [name for name in _DIRECTION_ANGLES if getattr(orientation, name) is None]
        if missing:
            message = "required field is missing (direction angles give u, v and w)"
            return None, [((name,), message) for name in missing]
    return form, []


def rotation_of(orientation: OrientationIn | None) -> tuple[np.ndarray, Problems]:
    """T (rows = local axes in vehicle coordinates) of an orientation block; identity if none."""
    if orientation is None:
        return np.eye(3), []
    form, problems = orientation_form(orientation)
    if form is None:
        return np.eye(3), problems
    if form == "euler":
        return rotation_matrix(
            np.radians(orientation.euler_deg), orientation.sequence or DEFAULT_SEQUENCE
        ), []
    if form == "matrix":
        rotation, problem = _nearest_rotation(np.array(orientation.matrix, float), "its rows")
        return rotation, [(("matrix",), problem)] if problem else []
    angles = np.array([getattr(orientation, name) for name in _DIRECTION_ANGLES], float)
    rotation, problem = _nearest_rotation(np.cos(np.radians(angles)), "the axes u, v, w")
    if problem:
        problem += "; each row holds the angles between one local axis and X, Y, Z"
    return rotation, [((), problem)] if problem else []


def euler_of(orientation: OrientationIn | None, rotation: np.ndarray) -> tuple[str, np.ndarray]:
    """The sequence and Euler angles (deg, about x, y, z) of a mount: as the file gives them,
    or, for another form, the angles of its rotation under the default sequence."""
    if orientation is not None and orientation.euler_deg is not None:
        sequence = orientation.sequence or DEFAULT_SEQUENCE
        return sequence, np.array(orientation.euler_deg, float)
    return DEFAULT_SEQUENCE, np.degrees(euler_angles(rotation, DEFAULT_SEQUENCE))


# --- inertia -------------------------------------------------------------------------------

_PRODUCTS = ("xy", "xz", "yz")
_MOMENTS = ("xx", "yy", "zz")


def inertia_of(inertia: InertiaIn) -> tuple[tuple[float, ...] | None, str, Problems]:
    """xx, yy, zz, xy, xz, yz (products of inertia) of an inertia block, and its form
    ("products" or "tensor")."""
    product_form = [key for key in (*_MOMENTS, *_PRODUCTS) if getattr(inertia, key) is not None]
    if inertia.tensor is not None:
        if product_form:
            message = (
                f"give either xx, yy, zz (with products xy, xz, yz) or tensor, not both "
                f"(got tensor and {', '.join(product_form)})"
            )
            return None, "tensor", [((), message)]
        tensor = np.array(inertia.tensor, float)
        asymmetry = np.abs(tensor - tensor.T)
        if asymmetry.max() > SYMMETRY_TOLERANCE * np.abs(tensor).max():
            i, j = np.unravel_index(np.argmax(asymmetry), asymmetry.shape)
            message = (
                f"the tensor is not symmetric: row {i + 1}, column {j + 1} holds "
                f"{tensor[i, j]:g}, row {j + 1}, column {i + 1} {tensor[j, i]:g}"
            )
            return None, "tensor", [(("tensor",), message)]
        symmetric = (tensor + tensor.T) / 2
        moments = tuple(float(symmetric[k, k]) for k in range(3))
        products = (-symmetric[0, 1], -symmetric[0, 2], -symmetric[1, 2])
        return (*moments, *(float(p) for p in products)), "tensor", []
    missing = [key for key in _MOMENTS if getattr(inertia, key) is None]
    if missing:
        message = "required field is missing (or give the whole tensor as `tensor`)"
        return None, "products", [((key,), message) for key in missing]
    values = [getattr(inertia, key) for key in _MOMENTS] + [
        getattr(inertia, key) or 0.0 for key in _PRODUCTS
    ]
    return tuple(float(v) for v in values), "products", []


def _plausibility(tensor: np.ndarray) -> int:
    """0: not positive definite; 1: positive definite but the principal moments break the
    triangle inequality (no real body has them); 2: a real body's tensor."""
    principal = np.linalg.eigvalsh(tensor)
    if principal[0] <= 0:
        return 0
    if principal[0] + principal[1] < principal[2] * (1 - 1e-9):
        return 1
    return 2


def _flipped(tensor: np.ndarray) -> np.ndarray:
    return 2 * np.diag(np.diag(tensor)) - tensor


def _sign_hint(form: str) -> str:
    if form == "tensor":
        return (
            "were products of inertia entered as the tensor's off-diagonals? The tensor holds "
            "them negated: [[xx, -xy, -xz], [-xy, yy, -yz], [-xz, -yz, zz]]"
        )
    return (
        "were the tensor's off-diagonals entered as products xy, xz, yz? Products enter the "
        "tensor negated ([[xx, -xy, -xz], [-xy, yy, -yz], [-xz, -yz, zz]]); "
        "`inertia: {tensor: [[...], [...], [...]]}` takes a tensor as it is"
    )


def inertia_findings(inertia: tuple[float, ...], form: str) -> tuple[str | None, str | None]:
    """(error, warning) about a body's inertia: not positive definite is an error; principal
    moments that break the triangle inequality are a warning. Either says so when flipping the
    signs of the off-diagonals would make the tensor physically more plausible."""
    tensor = np.array(inertia_tensor(*inertia), float)
    given, flipped = _plausibility(tensor), _plausibility(_flipped(tensor))
    plausible = flipped > given
    flip = "with the signs of the off-diagonals flipped"
    if given == 0:
        if plausible:
            return f"the tensor is not positive definite, {flip} it is: {_sign_hint(form)}", None
        message = (
            "the tensor is not positive definite; check the products of inertia (they enter "
            "with a minus sign, Eq. 13)"
        )
        return message, None
    if given == 1:
        principal = [  # 4 decimals, and small moments to 4 digits: not rounded to 0
            round(float(v), 4) if abs(v) >= 1 else float(f"{v:.4g}")
            for v in np.linalg.eigvalsh(tensor)
        ]
        hint = f"; {flip} they would not: {_sign_hint(form)}" if plausible else ""
        return None, (
            f"the principal moments {principal} break the triangle inequality (I1 + I2 >= I3), "
            f"so no real rigid body has this tensor; it is used as given{hint}"
        )
    return None, None


# --- elements ------------------------------------------------------------------------------


def attachment_of(stiffness: tuple[float, ...] | None) -> tuple[tuple | None, Problems]:
    """The series attachment stiffness in N/m, or None (rigid)."""
    if stiffness is None:
        return None, []
    if min(stiffness) <= 0:
        message = (
            f"each axis needs a stiffness > 0, got {list(stiffness)}: a bracket of zero "
            "stiffness holds nothing (leave the key out for a rigid attachment)"
        )
        return None, [((), message)]
    return tuple(k * N_PER_MM for k in stiffness), []


def rod_of(rod: RodIn) -> tuple[Rod | None, Problems]:
    errors: Problems = []
    ends = np.array(rod.rod.ends, float)
    length = float(np.linalg.norm(ends[1] - ends[0]))
    if length < SHORTEST_ROD:
        message = (
            f"the ends are {length:g} mm apart, less than the {SHORTEST_ROD:g} mm a rod "
            "needs: its axis runs from end 1 to end 2"
        )
        if 0 < length < SHORTEST_ROD:  # 0.22 mm: a rod of 220 mm typed in metres
            message += "; were the ends typed in metres (they are read in mm)?"
        errors.append((("rod", "ends"), message))
    if min(rod.rod.stiffness) <= 0:
        message = (
            f"each end's bushing needs a stiffness > 0, got {list(rod.rod.stiffness)} "
            "(in series, an end of zero stiffness holds nothing)"
        )
        errors.append((("rod", "stiffness"), message))
    if errors:
        return None, errors
    return Rod(
        name=rod.name,
        connects=rod.connects,
        ends=tuple(tuple(float(c) * MM for c in end) for end in ends),
        stiffness=tuple(k * N_PER_MM for k in rod.rod.stiffness),
        loss_factor=rod.loss_factor,
    ), []
