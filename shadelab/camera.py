"""Camera and transforms, in the row-vector convention of XNA and pyrr.

A point transforms as ``p_clip = [x, y, z, 1] @ world @ view @ projection``
(see ``docs/CONVENTIONS.md``): right-handed world, the camera looks down -Z
in view space.  The projections are pyrr's (``matrix44.create_perspective_projection``,
``create_orthogonal_projection``), written out here with the same operations in the same
order, so they are bit for bit pyrr's (``tests/test_camera.py`` holds them to pyrr) without
pyrr's ~30 ms import on a cold start; this module validates the arguments first so that a
bad camera fails with a clear error, not NaN pixels.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import F32_MAX, StrictAttributes, f32_range, finite_float, flag, number_array, show
from .errors import InvalidArgumentError

__all__ = [
    "look_at",
    "perspective",
    "orthographic",
    "Camera",
    "as_matrix",
    "DEPTH_RATIO_WARN",
]

#: far/near ratio past which the default (non-reversed) depth buffer is
#: expected to z-fight for surfaces 0.1 % apart; :class:`Camera` warns there.
DEPTH_RATIO_WARN = 1e4


_finite = finite_float  # the input rule (shadelab/_validate.py): a string is never a number


def _vec3(name: str, value: ArrayLike) -> tuple[float, float, float]:
    """Three finite floats; a tuple or list of three plain numbers is checked without numpy (per frame)."""
    if (type(value) is tuple or type(value) is list) and len(value) == 3:
        x, y, z = value
        if (type(x) is float or type(x) is int) and (type(y) is float or type(y) is int) \
                and (type(z) is float or type(z) is int):
            x, y, z = float(x), float(y), float(z)
            if -F32_MAX <= x <= F32_MAX and -F32_MAX <= y <= F32_MAX and -F32_MAX <= z <= F32_MAX:
                return (x, y, z)  # finite and within float32 (NaN and inf fail the comparisons)
    a = number_array(name, value, "3 numbers")
    if a.shape != (3,):
        raise InvalidArgumentError(f"{name}: expected 3 components, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidArgumentError(f"{name}: expected finite values, got {a.tolist()}")
    f32_range(name, a)
    return (float(a[0]), float(a[1]), float(a[2]))


def as_matrix(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """Validate a 4x4 matrix argument (finite, shape (4, 4)) and return it as float64."""
    a = number_array(name, value, "a 4x4 matrix of numbers")
    if a.shape == (16,):
        a = a.reshape(4, 4)
    if a.shape != (4, 4):
        raise InvalidArgumentError(f"{name}: expected a 4x4 matrix, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise InvalidArgumentError(f"{name}: expected finite values, got {int(np.sum(~np.isfinite(a)))} non-finite")
    return a


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 1.0, 0.0)) -> NDArray[np.float64]:
    """View matrix of a camera at ``eye`` looking at ``target`` (row-vector, right-handed).

    Parameters
    ----------
    eye : array_like
        The camera's position, 3 finite numbers.
    target : array_like
        The point it looks at (not ``eye``).
    up : array_like, optional
        The world's up direction (not parallel to ``target - eye``).

    Returns
    -------
    numpy.ndarray
        The float64 4x4 row-vector view matrix.

    Raises
    ------
    InvalidArgumentError
        Non-finite input, ``eye == target``, or ``up`` parallel to the view direction.
    """
    e, t, u = _vec3("eye", eye), _vec3("target", target), _vec3("up", up)
    # plain float arithmetic: this runs every frame of a moving camera, and
    # numpy's cross/normalise on 3-vectors cost ~0.1 ms each
    fx, fy, fz = t[0] - e[0], t[1] - e[1], t[2] - e[2]
    fn = math.sqrt(fx * fx + fy * fy + fz * fz)
    if fn == 0.0:
        raise InvalidArgumentError(f"target: must differ from eye, both are {list(e)}")
    fx, fy, fz = fx / fn, fy / fn, fz / fn
    sx, sy, sz = fy * u[2] - fz * u[1], fz * u[0] - fx * u[2], fx * u[1] - fy * u[0]   # f x up
    sn = math.sqrt(sx * sx + sy * sy + sz * sz)
    un = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    if sn <= 1e-12 * max(un, 1e-300):
        raise InvalidArgumentError(
            f"up: must not be parallel to the view direction {show([fx * fn, fy * fn, fz * fn])}, got {list(u)}")
    sx, sy, sz = sx / sn, sy / sn, sz / sn
    ux, uy, uz = sy * fz - sz * fy, sz * fx - sx * fz, sx * fy - sy * fx                # s x f
    # row-vector view matrix: columns are the camera axes (s, u, -f); last row the translation
    return np.array([
        [sx, ux, -fx, 0.0],
        [sy, uy, -fy, 0.0],
        [sz, uz, -fz, 0.0],
        [-(sx * e[0] + sy * e[1] + sz * e[2]), -(ux * e[0] + uy * e[1] + uz * e[2]),
         fx * e[0] + fy * e[1] + fz * e[2], 1.0],
    ])


def perspective(fov_y: float, aspect: float, near: float, far: float, *,
                reversed_z: bool = False) -> NDArray[np.float64]:
    """Perspective projection (row-vector), ``fov_y`` in degrees.

    With ``reversed_z`` the depth range is mapped far -> 0, near -> 1 for a
    zero-to-one clip space (``glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE)``)
    so that a float depth buffer keeps precision at distance.

    Parameters
    ----------
    fov_y : float
        The vertical field of view in degrees, in (0, 180).
    aspect : float
        Width / height, > 0.
    near, far : float
        The clip distances along -Z, ``0 < near < far``.
    reversed_z : bool, optional
        Map far -> 0 and near -> 1 (zero-to-one clip space).

    Returns
    -------
    numpy.ndarray
        The float64 4x4 row-vector projection matrix.

    Raises
    ------
    InvalidArgumentError
        ``fov_y`` outside (0, 180), ``aspect <= 0``, ``near <= 0``, ``far <= near``
        or any non-finite value.
    """
    numeric = (type(fov_y) in _NUMBER_TYPES and type(aspect) in _NUMBER_TYPES and type(near) in _NUMBER_TYPES
               and type(far) in _NUMBER_TYPES and type(reversed_z) is bool)
    key = (fov_y, aspect, near, far, reversed_z)
    hit = _PERSPECTIVES.get(key) if numeric else None
    if hit is not None:
        return hit.copy()
    fov = _finite("fov_y", fov_y)
    asp = _finite("aspect", aspect)
    n = _finite("near", near)
    f = _finite("far", far)
    if not 0.0 < fov < 180.0:
        raise InvalidArgumentError(f"fov_y: expected degrees in (0, 180), got {fov}")
    if asp <= 0.0:
        raise InvalidArgumentError(f"aspect: expected > 0, got {asp}")
    if n <= 0.0:
        raise InvalidArgumentError(f"near: expected > 0, got {n}")
    if f <= n:
        raise InvalidArgumentError(f"far: expected > near ({n}), got {f}")
    m = _perspective(fov, asp, n, f, bool(reversed_z))
    if numeric:
        if len(_PERSPECTIVES) >= 64:
            _PERSPECTIVES.clear()
        _PERSPECTIVES[key] = m.copy()
    return m


#: perspective() results by their (numeric) arguments: a camera that moves keeps its projection,
#: and building the matrix costs more than a lookup
_PERSPECTIVES: dict[tuple, NDArray[np.float64]] = {}
_NUMBER_TYPES = (int, float, np.float64, np.float32, np.int64)


def _perspective(fov: float, asp: float, n: float, f: float, reversed_z: bool) -> NDArray[np.float64]:
    if not reversed_z:
        # pyrr's create_perspective_projection and _from_bounds(-xmax, xmax, -ymax, ymax, n, f), op for op
        ymax = n * float(np.tan(fov * np.pi / 360.0))
        xmax = ymax * asp
        left, right, bottom, top = -xmax, xmax, -ymax, ymax
        return np.array(((2.0 * n / (right - left), 0.0, 0.0, 0.0),
                         (0.0, 2.0 * n / (top - bottom), 0.0, 0.0),
                         ((right + left) / (right - left), (top + bottom) / (top - bottom), -(f + n) / (f - n), -1.0),
                         (0.0, 0.0, -2.0 * f * n / (f - n), 0.0)), dtype=np.float64)
    t = 1.0 / math.tan(math.radians(fov) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = t / asp
    m[1, 1] = t
    # z_clip = n*f/(f-n) + z*n/(f-n), w_clip = -z  => depth = z_clip/w_clip: near->1, far->0
    m[2, 2] = n / (f - n)
    m[3, 2] = n * f / (f - n)
    m[2, 3] = -1.0
    return m


def orthographic(left: float, right: float, bottom: float, top: float, near: float, far: float) -> NDArray[np.float64]:
    """Orthographic projection (row-vector); ``near``/``far`` are distances along -Z.

    Parameters
    ----------
    left, right : float
        The view volume's x range (different).
    bottom, top : float
        Its y range (different).
    near, far : float
        Its distances along -Z (different).

    Returns
    -------
    numpy.ndarray
        The float64 4x4 row-vector projection matrix.

    Raises
    ------
    InvalidArgumentError
        When a value is not finite or a range is empty.
    """
    l_, r = _finite("left", left), _finite("right", right)
    b, t = _finite("bottom", bottom), _finite("top", top)
    n, f = _finite("near", near), _finite("far", far)
    if r == l_:
        raise InvalidArgumentError(f"right: must differ from left ({l_})")
    if t == b:
        raise InvalidArgumentError(f"top: must differ from bottom ({b})")
    if f == n:
        raise InvalidArgumentError(f"far: must differ from near ({n})")
    # pyrr's create_orthogonal_projection, op for op
    rml, tmb, fmn = r - l_, t - b, f - n
    return np.array(((2.0 / rml, 0.0, 0.0, 0.0),
                     (0.0, 2.0 / tmb, 0.0, 0.0),
                     (0.0, 0.0, -2.0 / fmn, 0.0),
                     (-(r + l_) / rml, -(t + b) / tmb, -(f + n) / fmn, 1.0)), dtype=np.float64)


@dataclass(init=False)
class Camera(StrictAttributes):
    """A perspective (or orthographic) camera.

    ``view`` and ``projection`` give row-vector matrices for
    :class:`~shadelab.BasicEffect`.  ``aspect=None`` takes the aspect of the
    render target at draw time.

    Parameters
    ----------
    eye : (float, float, float)
        The camera's position.
    target : (float, float, float)
        The point it looks at.
    up : (float, float, float)
        The world's up direction (not parallel to ``target - eye``).
    fov_y : float
        The vertical field of view in degrees, in (0, 180) (perspective only).
    near, far : float
        The clip distances along -Z.
    aspect : float or None
        Width / height; None: the target's at draw time.
    ortho_height : float or None
        The height of an orthographic view volume; None: perspective.
    reversed_z : bool
        Reversed-Z depth (far -> 0, near -> 1) for a float depth buffer.

    Raises
    ------
    InvalidArgumentError
        When a field is not valid (checked on creation and by :meth:`validate`).
    """

    eye: tuple[float, float, float] = (0.0, 0.0, 5.0)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fov_y: float = 45.0
    near: float = 0.1
    far: float = 100.0
    aspect: float | None = None
    ortho_height: float | None = None
    reversed_z: bool = False
    _warned: bool = field(default=False, repr=False, compare=False)
    _view: tuple | None = field(default=None, init=False, repr=False, compare=False)  # (eye, target, up), matrix

    def __init__(self, eye: tuple[float, float, float] = (0.0, 0.0, 5.0),
                 target: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 up: tuple[float, float, float] = (0.0, 1.0, 0.0), fov_y: float = 45.0, near: float = 0.1,
                 far: float = 100.0, aspect: float | None = None, ortho_height: float | None = None,
                 reversed_z: bool = False, _warned: bool = False) -> None:
        # the fields in one step (a camera per frame is common: ten checked assignments cost more than
        # the checks of validate), then every one of them checked
        self.__dict__.update(eye=eye, target=target, up=up, fov_y=fov_y, near=near, far=far, aspect=aspect,
                             ortho_height=ortho_height, reversed_z=reversed_z, _warned=_warned, _view=None)
        self.validate()

    def validate(self) -> None:
        """Check every field; raises :class:`InvalidArgumentError` naming the bad one.

        Raises
        ------
        InvalidArgumentError
            Naming the first field that is not valid.
        """
        self.__dict__["_view"] = None
        self.view  # noqa: B018 - look_at checks eye, target and up (and keeps the matrix)
        flag("reversed_z", self.reversed_z)
        if self.aspect is not None and not _finite("aspect", self.aspect) > 0.0:
            raise InvalidArgumentError(f"aspect: expected > 0, got {float(self.aspect)}")
        if self.ortho_height is None:
            perspective(self.fov_y, 1.0 if self.aspect is None else self.aspect, self.near, self.far)
        else:
            _finite("fov_y", self.fov_y)
            h = _finite("ortho_height", self.ortho_height)
            if h <= 0:
                raise InvalidArgumentError(f"ortho_height: expected > 0, got {h}")
            orthographic(-1, 1, -1, 1, self.near, self.far)

    @property
    def view(self) -> NDArray[np.float64]:
        """``look_at(eye, target, up)``, kept while those three stay the same (tuples compared by value)."""
        key = (self.eye, self.target, self.up)
        cached = self._view
        if cached is not None and type(self.eye) is tuple and type(self.target) is tuple and type(self.up) is tuple \
                and cached[0] == key:
            return cached[1].copy()
        m = look_at(*key)
        self.__dict__["_view"] = (key, m.copy())   # a private cache: no need of the checked assignment
        return m

    def projection_for(self, aspect: float) -> NDArray[np.float64]:
        """Projection matrix for a target of the given aspect (width / height).

        Parameters
        ----------
        aspect : float
            The target's width / height (used when the camera's ``aspect`` is None).

        Returns
        -------
        numpy.ndarray
            The float64 4x4 row-vector projection matrix.

        Raises
        ------
        InvalidArgumentError
            When the camera's fields give no valid projection.
        """
        a = aspect
        if self.aspect is not None:
            a = _finite("aspect", self.aspect)
            if a <= 0.0:
                raise InvalidArgumentError(f"aspect: expected > 0, got {a}")
        if self.ortho_height is not None:
            h = _finite("ortho_height", self.ortho_height)
            if h <= 0.0:
                raise InvalidArgumentError(f"ortho_height: expected > 0, got {h}")
            h /= 2.0
            return orthographic(-h * a, h * a, -h, h, self.near, self.far)
        p = perspective(self.fov_y, a, self.near, self.far, reversed_z=self.reversed_z)  # checks the fields
        ratio = float(self.far) / float(self.near)
        if not self.reversed_z and ratio > DEPTH_RATIO_WARN and not self._warned:
            self._warned = True
            warnings.warn(
                f"Camera far/near = {ratio:.3g} exceeds {DEPTH_RATIO_WARN:.0e}: a fixed-point depth buffer will "
                "z-fight on nearby surfaces; use Camera(reversed_z=True) with a float depth buffer",
                RuntimeWarning,
                stacklevel=3,
            )
        return p

    @property
    def position(self) -> NDArray[np.float64]:
        """``eye`` as a float64 (3,) array."""
        return np.asarray(self.eye, dtype=np.float64)
