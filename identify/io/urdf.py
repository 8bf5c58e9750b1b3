"""URDF models as serial chains: safe loading, chain selection, exact axes, the model's DH table.

This module owns everything between a URDF (a file, or the bytes of an upload) and
the kinematic chain the identification works on:

* **Loading** (:func:`load_urdf`). The XML is parsed here first, by a hardened lxml
  parser (no entity expansion, no DTD loading, no network), and any ``DOCTYPE`` or
  ``ENTITY`` declaration is refused outright, so that XML bombs and external
  entities never reach yourdfpy (whose own parser expands internal entities). The
  cleaned tree is then handed to yourdfpy. The link/joint graph is checked before
  yourdfpy builds its scene graph: one root, one parent per link, every joint's
  links defined, no loops, finite numbers. Every problem is a one-line
  :class:`~identify.errors.UrdfError`.
* **Meshes**. ``package://``, ``file://`` and relative mesh names are looked up in
  the URDF's folder and up to :data:`MESH_SEARCH_LEVELS` parents, trying the name
  and then shorter tails of it (so ``package://pkg/robots/x/meshes/a.dae`` is found
  as ``meshes/a.dae`` beside ``urdf/``), but a file is only taken (symlinks
  resolved) from below the URDF's folder, its package (the parent of a ``urdf/``
  folder) or a package root the user named in ``ROS_PACKAGE_PATH``
  (:mod:`identify.paths`): an absolute or ``../..`` name that leads elsewhere is
  not found. For uploaded bytes, meshes are only looked up inside an explicitly
  given ``mesh_dir``. A mesh that cannot be found (or read) is left out and
  reported in one note, never raised.
* **Extensions**. Elements and attributes with an undeclared namespace prefix
  (Gazebo's ``sensor:``/``controller:`` in the official Fetch URDF) are dropped, as
  ROS's parser ignores them; any other XML fault is still refused. Lengths are
  capped at :data:`MAX_ABS_LENGTH`.
* **The serial chain** (:func:`serial_chain`) from a base link to an end link.
  Fixed joints are folded into the next joint's origin (or the end offset);
  revolute, continuous (both ``R``) and prismatic (``P``) joints are the chain's
  joints. Defaults, for arms with grippers and for trees: the base is the root
  link; from it the chain descends, at each link, into the one child branch that
  holds the most movable joints (mimic joints counted), and stops at a link where
  two branches tie (the fingers of a gripper, which are symmetric, or two arms) or
  where only fixed joints remain. Wheels and heads are shorter branches than the
  arm and are passed by; mimic joints never enter the chain. The end link is then
  the link rigidly attached to the last chain joint whose origin lies farthest out
  along the last joint axis (the tool point: ``tool0``, ``panda_hand_tcp``, an
  ``end_effector`` link); on a tie a leaf link wins, then the first in the file.
* **Kinematics of the chain** (:class:`UrdfChain`): joint frames, exact joint axes
  (as lines in the base link's frame) and the end link pose at any configuration,
  vectorised over configurations. yourdfpy's own forward kinematics stays the
  independent reference the tests compare with.
* **The model's DH table** (:func:`model_identification`): the exact axes at a
  configuration go through :func:`identify.pipeline.identify_axes`, the same line
  geometry, conventions and warnings as measured axes. The last axis's point is
  the foot of the end link origin (or of a tracked point, when given) on it, so
  that frame n sits where a recording of that point would put it.

Long because hostile-file-safe loading, chain selection and the exact axes share the
parsed tree, and the safety checks must see every element of it.
"""

from __future__ import annotations

import io
import math
import os
import stat
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from dhscope.identify.errors import UrdfError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.geometry.conventions import Conventions
from dhscope.identify.geometry.fits import JointAxis
from dhscope.identify.io.paths import package_roots, resolve_inside, urdf_roots
from dhscope.identify.io.recording import JointType
from dhscope.identify.pipeline import Identification, identify_axes

MAX_URDF_BYTES: int = 16 * 2**20
"""Largest URDF read (bytes). Real arm URDFs are 10-100 kB and a humanoid's a few
MB; this bounds the memory and time a hostile upload can take."""

MAX_LINKS: int = 4096
"""Most links (and joints) in one URDF; bounds the graph work, far above real robots."""

MAX_CHAIN_JOINTS: int = 64
"""Most movable joints in one serial chain (the recordings' own bound)."""

MESH_SEARCH_LEVELS: int = 2
"""Parents of the URDF's folder searched for meshes: ``urdf/`` beside ``meshes/``
is one level; a package root two levels up covers ``robots/x/urdf/``."""

AXIS_MIN_NORM: float = 1e-9
"""A joint axis shorter than this (URDF ``<axis xyz="0 0 0">``) has no direction."""

MAX_MESH_BYTES: int = 64 * 2**20
"""Largest mesh file loaded (64 MiB): a robot's visual meshes are a few MB each; a
2 GiB (sparse) STL took the server to 5.9 GB. Larger ones are left out, with a note."""

TIE_DISTANCE: float = 1e-9
"""Rigid links whose origins lie within this (m) of each other along the last axis
are equally far out: the first in the file is the end link."""

DEFAULT_PRISMATIC_LIMITS: tuple[float, float] = (-0.1, 0.1)
"""Limits (m) given to a prismatic joint whose URDF has none (URDF requires them;
the value only matters for sweep ranges)."""

ROTATION_TOLERANCE: float = 1e-6
"""A fixed-joint origin must be a rotation to this (|R^T R - I|); URDF's rpy
always is, so this only catches non-finite or absurd inputs after folding."""

MAX_ABS_LENGTH: float = 1e3
"""Largest |coordinate| (m) of a joint origin or prismatic limit, as in robot YAML
files: an arm is metres across; 1e150 or 1e308 would turn forward kinematics into
overflow and NaN tables."""

MAX_ABS_ANGLE: float = 200 * math.pi
"""Largest |revolute limit| (rad) accepted, as in robot YAML files (100 turns)."""

MOVABLE_TYPES: dict[str, JointType] = {"revolute": "R", "continuous": "R", "prismatic": "P"}
"""URDF joint types that are chain joints, and their letter."""

Source = str | os.PathLike[str] | bytes

_FORBIDDEN_MARKUP = (b"<!doctype", b"<!entity")


@dataclass(frozen=True)
class UrdfModel:
    """A loaded URDF: the yourdfpy model plus what the loader noticed."""

    urdf: Any
    """The ``yourdfpy.URDF`` (scene graph built; meshes that were found loaded).
    The viewer passes it to ``viser.extras.ViserUrdf``."""
    source: str
    """The file path, or the upload's name (for messages)."""
    path: Path | None
    """The file, when loaded from one."""
    notes: tuple[str, ...] = ()
    """What was handled rather than raised (meshes left out...)."""

    @property
    def name(self) -> str:
        """The robot's name attribute."""
        return str(self.urdf.robot.name or "robot")


@dataclass(frozen=True)
class ChainJoint:
    """One movable joint of the serial chain, fixed joints before it folded in."""

    name: str
    """URDF joint name."""
    type: JointType
    """R (revolute or continuous) or P (prismatic)."""
    urdf_type: str
    """The URDF type: ``revolute``, ``continuous`` or ``prismatic``."""
    parent: str
    """URDF parent link."""
    child: str
    """URDF child link (the link this joint moves)."""
    origin: np.ndarray
    """(4, 4) this joint's frame in the frame of the previous chain joint's child
    link (the base link for joint 1), every fixed joint in between folded in."""
    axis: np.ndarray
    """(3,) unit axis in this joint's frame (URDF ``<axis>``, normalised)."""
    lower: float
    """Lower limit (rad or m). Continuous joints: -pi (one turn is the useful range)."""
    upper: float
    """Upper limit (rad or m). Continuous joints: +pi."""


@dataclass(frozen=True)
class UrdfChain:
    """The serial chain of a URDF from ``base_link`` to ``end_link``, in the base link's frame."""

    name: str
    """Robot name (the URDF's ``<robot name>``)."""
    source: str
    """URDF file path or upload name."""
    base_link: str
    """Link whose frame is the chain's base frame."""
    end_link: str
    """Link at the end of the chain (a tracked point is fixed in it)."""
    joints: tuple[ChainJoint, ...]
    """Movable joints 1..n, base to end."""
    end_offset: np.ndarray
    """(4, 4) the end link's pose in the last joint's child link (fixed joints folded)."""
    model: UrdfModel
    """The loaded URDF the chain was taken from."""
    notes: tuple[str, ...] = field(default_factory=tuple)
    """The loader's notes plus how the chain was chosen."""

    @property
    def n(self) -> int:
        """Number of chain joints."""
        return len(self.joints)

    @property
    def joint_types(self) -> str:
        """R/P per joint, e.g. ``RRRRRR``."""
        return "".join(j.type for j in self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """URDF names of the chain joints."""
        return tuple(j.name for j in self.joints)

    @property
    def limits(self) -> np.ndarray:
        """(n, 2) lower and upper limits (rad, m)."""
        return np.array([[j.lower, j.upper] for j in self.joints]).reshape(-1, 2)

    @property
    def path(self) -> Path | None:
        """The URDF file, when loaded from one."""
        return self.model.path

    def _check_q(self, q: np.ndarray | Sequence[float]) -> np.ndarray:
        arr = np.asarray(q, dtype=float)
        if arr.shape[-1:] != (self.n,):
            raise UrdfError(
                f"{arr.shape[-1] if arr.ndim else 1} joint values for a chain of {self.n} joints",
                self.source,
            )
        return arr

    def joint_frames(self, q: np.ndarray | Sequence[float]) -> np.ndarray:
        """Poses of the joint frames in the base link's frame: q (..., n) -> (..., n, 4, 4).

        Frame i is joint i's frame before its own motion (the motion leaves the
        joint's axis where it is, so these frames carry the axes at ``q``).
        """
        frames, _ = self._forward(self._check_q(q))
        return frames

    def end_pose(self, q: np.ndarray | Sequence[float]) -> np.ndarray:
        """Pose of the end link in the base link's frame: q (..., n) -> (..., 4, 4)."""
        _, end = self._forward(self._check_q(q))
        return end

    def _forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        batch = q.shape[:-1]
        current = np.broadcast_to(np.eye(4), (*batch, 4, 4)).copy()
        frames = np.empty((*batch, self.n, 4, 4))
        for i, joint in enumerate(self.joints):
            current = current @ joint.origin
            frames[..., i, :, :] = current
            current = current @ _joint_motion(joint, q[..., i])
        return frames, current @ self.end_offset

    def joint_axes(
        self, q: np.ndarray | Sequence[float], *, tracked_point: np.ndarray | None = None
    ) -> tuple[JointAxis, ...]:
        """The exact joint axes at ``q``, as directed lines in the base link's frame.

        Each axis's point is its joint frame's origin, except the last one's: the
        foot on the last axis of the end link origin, or of ``tracked_point`` (m,
        in the end link's frame) when given. That is where the identification puts
        frame n (the foot of the tracked point on the last axis).

        Args:
            q: (n,) joint values (rad, m).
            tracked_point: A point fixed in the end link (m, end link frame).
        """
        arr = self._check_q(q)
        if arr.ndim != 1:
            raise UrdfError("joint axes need one configuration, not a batch", self.source)
        frames, end = self._forward(arr)
        axes = []
        for i, joint in enumerate(self.joints):
            direction = frames[i, :3, :3] @ joint.axis
            axes.append(JointAxis(joint.type, frames[i, :3, 3].copy(), direction))
        local = np.zeros(3) if tracked_point is None else np.asarray(tracked_point, dtype=float)
        target = (end @ np.append(local, 1.0))[:3]
        last = axes[-1]
        foot = last.point + ((target - last.point) @ last.direction) * last.direction
        axes[-1] = JointAxis(last.joint_type, foot, last.direction)
        return tuple(axes)

    def home(self) -> np.ndarray:
        """A reference configuration: 0 where it is inside the limits, else mid-range.

        (A method, unlike :attr:`identify.robots.RobotModel.home`: it is computed
        from the limits, not stated by a robot file.)
        """
        lim = self.limits
        zero_inside = (lim[:, 0] <= 0.0) & (lim[:, 1] >= 0.0)
        return np.where(zero_inside, 0.0, lim.mean(axis=1))


def _rotation_matrices(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: rotations about unit ``axis`` by ``angle`` (...,) -> (..., 3, 3)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def _joint_motion(joint: ChainJoint, q: np.ndarray) -> np.ndarray:
    """The joint's own motion at values q (...,): rotation about or translation along its axis."""
    out = np.broadcast_to(np.eye(4), (*q.shape, 4, 4)).copy()
    if joint.type == "R":
        out[..., :3, :3] = _rotation_matrices(joint.axis, q)
    else:
        out[..., :3, 3] = q[..., None] * joint.axis
    return out


# --------------------------------------------------------------------------- loading


def _read_source(source: Source, name: str | None) -> tuple[bytes, str, Path | None]:
    if isinstance(source, bytes | bytearray | memoryview):
        data = bytes(source)
        label = name or "upload"
        if len(data) > MAX_URDF_BYTES:
            raise UrdfError(f"{len(data):,} bytes is over the limit of {MAX_URDF_BYTES:,}", label)
        return data, label, None
    path = Path(source)
    label = name or str(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise UrdfError("does not exist", label) from None
    except (OSError, ValueError) as exc:
        raise UrdfError(f"cannot read: {getattr(exc, 'strerror', None) or exc}", label) from None
    if path.is_dir():
        raise UrdfError("is a folder, not a URDF file", label)
    if not stat.S_ISREG(info.st_mode):  # a FIFO would block the open, a device never end
        raise UrdfError("not a regular file (a FIFO or device?)", label)
    if info.st_size > MAX_URDF_BYTES:
        raise UrdfError(f"{info.st_size:,} bytes is over the limit of {MAX_URDF_BYTES:,}", label)
    try:
        with path.open("rb") as handle:
            data = handle.read(MAX_URDF_BYTES + 1)
    except OSError as exc:
        raise UrdfError(f"cannot read: {exc.strerror or exc}", label) from None
    if len(data) > MAX_URDF_BYTES:
        raise UrdfError(f"over the limit of {MAX_URDF_BYTES:,} bytes", label)
    return data, label, path


def _safe_xml(data: bytes, label: str) -> bytes:
    """Parse with entity expansion, DTDs and network off; refuse DOCTYPE/ENTITY; re-serialise."""
    from lxml import etree

    lowered = data.lower()
    if any(marker in lowered for marker in _FORBIDDEN_MARKUP):
        raise UrdfError(
            "DOCTYPE or ENTITY declarations are not accepted in a URDF "
            "(they could expand without bound or fetch files)",
            label,
        )
    parser = _hardened_parser(etree)
    try:
        try:
            root = etree.fromstring(data, parser=parser)
        except etree.XMLSyntaxError:
            # ROS's parser ignores namespaces: the official Fetch URDF's <gazebo> block
            # uses an undeclared sensor: prefix. Only that error is forgiven.
            root = (
                _parse_ignoring_prefixes(data, etree)
                if _only_undeclared_prefixes(parser.error_log)  # this parse's own log
                else None
            )
            if root is None:
                raise
    except etree.XMLSyntaxError as exc:
        line = getattr(exc, "lineno", None)
        message = str(exc.msg if hasattr(exc, "msg") else exc).split(", line")[0]
        raise UrdfError(f"not XML: {message}", label, line) from None
    except ValueError as exc:  # e.g. a unicode string with an encoding declaration
        raise UrdfError(f"not XML: {exc}", label) from None
    if root is None:
        raise UrdfError("not XML: empty document", label)
    if root.getroottree().docinfo.doctype:
        raise UrdfError("DOCTYPE declarations are not accepted in a URDF", label)
    tag = etree.QName(root).localname if isinstance(root.tag, str) else str(root.tag)
    if tag != "robot":
        raise UrdfError(f"not a URDF: the root element is <{tag}>, not <robot>", label)
    for element in root.iter():
        if not isinstance(element.tag, str):  # entity references left unexpanded
            raise UrdfError("entity references are not accepted in a URDF", label)
    return etree.tostring(root)


def _hardened_parser(etree: Any, *, recover: bool = False) -> Any:
    return etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=False,
        remove_blank_text=True,
        remove_comments=True,
        remove_pis=True,
        recover=recover,
    )


def _only_undeclared_prefixes(log: Any) -> bool:
    """Every error in an lxml error log is an undeclared namespace prefix."""
    errors = list(log)
    return bool(errors) and all(e.type_name == "NS_ERR_UNDEFINED_NAMESPACE" for e in errors)


def _parse_ignoring_prefixes(data: bytes, etree: Any) -> Any | None:
    """Parse XML whose only fault is undeclared prefixes, dropping the prefixed parts.

    libxml2's recovery is used only after the strict parse showed nothing but
    namespace errors, and its own log is checked again: any other error is raised
    as the strict parser would. Elements (with their content) and attributes named
    ``prefix:name`` are removed: URDF itself has no namespaced names, so they are
    simulator extensions dhscope does not read. None when anything else is wrong.
    """
    parser = _hardened_parser(etree, recover=True)
    root = etree.fromstring(data, parser=parser)
    if root is None or not _only_undeclared_prefixes(parser.error_log):
        return None
    for element in list(root.iter()):
        if isinstance(element.tag, str) and ":" in element.tag and element is not root:
            parent = element.getparent()
            if parent is not None:
                parent.remove(element)
            continue
        for key in [k for k in element.attrib if ":" in k and not k.startswith("{")]:
            del element.attrib[key]
    return root


def _parse_robot(xml: bytes, label: str) -> Any:
    import yourdfpy

    try:
        parsed = yourdfpy.URDF.load(
            io.BytesIO(xml),
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy raises bare ValueError/TypeError/AttributeError
        raise UrdfError(f"not a valid URDF: {_one_line(exc)}", label) from None
    return parsed.robot


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text[:200]


def _check_graph(robot: Any, label: str) -> None:
    """One tree: unique names, defined links, one parent per link, one root, no loops."""
    links = [link.name for link in robot.links]
    if not links:
        raise UrdfError("no links", label)
    if len(links) > MAX_LINKS or len(robot.joints) > MAX_LINKS:
        raise UrdfError(f"more than {MAX_LINKS} links or joints", label)
    names = set()
    for name in links:
        if name in names:
            raise UrdfError(f"link {name!r} is defined twice", label)
        names.add(name)
    if not robot.joints:
        raise UrdfError("no joints: a URDF needs joints to form a chain", label)
    parent_of: dict[str, str] = {}
    joint_names = set()
    for joint in robot.joints:
        if joint.name in joint_names:
            raise UrdfError(f"joint {joint.name!r} is defined twice", label)
        joint_names.add(joint.name)
        for role, link in (("parent", joint.parent), ("child", joint.child)):
            if link not in names:
                raise UrdfError(f"joint {joint.name!r}: {role} link {link!r} is not defined", label)
        if joint.parent == joint.child:
            raise UrdfError(f"joint {joint.name!r} connects link {joint.child!r} to itself", label)
        if joint.child in parent_of:
            raise UrdfError(
                f"link {joint.child!r} has two parent joints ({parent_of[joint.child]!r}, "
                f"{joint.name!r}): a loop or closed chain, not a tree",
                label,
            )
        parent_of[joint.child] = joint.name
        _check_joint_numbers(joint, label)
    roots = [name for name in links if name not in parent_of]
    if not roots:
        raise UrdfError("every link has a parent: the joints form a loop", label)
    if len(roots) > 1:
        shown = ", ".join(roots[:3]) + (" ..." if len(roots) > 3 else "")
        raise UrdfError(f"{len(roots)} links have no parent ({shown}): not one tree", label)
    children: dict[str, list[str]] = {}
    for joint in robot.joints:
        children.setdefault(joint.parent, []).append(joint.child)
    seen, stack = {roots[0]}, [roots[0]]
    while stack:
        for child in children.get(stack.pop(), ()):
            if child not in seen:
                seen.add(child)
                stack.append(child)
    if len(seen) != len(links):
        raise UrdfError("some links are not connected to the root: the joints form a loop", label)


def _check_joint_numbers(joint: Any, label: str) -> None:
    if joint.type not in (*MOVABLE_TYPES, "fixed", "floating", "planar"):
        raise UrdfError(f"joint {joint.name!r}: unknown type {joint.type!r}", label)
    if joint.origin is not None and not np.all(np.isfinite(joint.origin)):
        raise UrdfError(f"joint {joint.name!r}: origin is not finite", label)
    if joint.origin is not None:
        largest = float(np.abs(np.asarray(joint.origin, dtype=float)[:3, 3]).max())
        if largest > MAX_ABS_LENGTH:
            raise UrdfError(
                f"joint {joint.name!r}: origin coordinate {largest:.6g} m is beyond "
                f"{MAX_ABS_LENGTH:g} m",
                label,
            )
    if joint.type in MOVABLE_TYPES:
        axis = _raw_axis(joint)
        if not np.all(np.isfinite(axis)) or float(np.abs(axis).max()) < AXIS_MIN_NORM:
            raise UrdfError(f"joint {joint.name!r}: axis has no direction", label)
        # Unit length from here on, for yourdfpy's scene graph too (it squares the
        # components: 1e308 overflowed into a NaN axis).
        scaled = _joint_axis_vector(joint)
        joint.axis = scaled / np.linalg.norm(scaled)
    limit = joint.limit
    if limit is not None:
        for bound in (limit.lower, limit.upper):
            if bound is not None and not math.isfinite(float(bound)):
                raise UrdfError(f"joint {joint.name!r}: limits are not finite", label)
            cap, unit = (
                (MAX_ABS_LENGTH, "m") if joint.type == "prismatic" else (MAX_ABS_ANGLE, "rad")
            )
            if bound is not None and abs(float(bound)) > cap:
                raise UrdfError(
                    f"joint {joint.name!r}: limit {float(bound):.6g} {unit} is beyond "
                    f"{cap:g} {unit}",
                    label,
                )


def _raw_axis(joint: Any) -> np.ndarray:
    """The ``<axis xyz>`` as written (x when absent; NaN when not 3 numbers)."""
    axis = np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.asarray(joint.axis, dtype=float)
    return axis.reshape(-1)[:3] if axis.size >= 3 else np.full(3, np.nan)


def _joint_axis_vector(joint: Any) -> np.ndarray:
    """The axis scaled by its largest component (checked non-zero and finite): its
    norm is then 1..sqrt(3), so normalising it cannot overflow (``1e308 1e308 0``
    squared is infinite, and the table came out all NaN) or underflow."""
    axis = _raw_axis(joint)
    return axis / float(np.abs(axis).max())


def _mesh_resolver(
    search_dirs: Sequence[Path], roots: Sequence[Path], oversize: list[str] | None = None
) -> Callable[..., str]:
    """A yourdfpy filename handler: the existing file for a mesh name, or '' when none.

    Only files that (symlinks resolved) lie below one of ``roots`` are ever returned:
    a mesh named ``/etc/...``, ``file:///...`` or ``../../..`` that leads elsewhere is
    treated as not found. Nor is a file over :data:`MAX_MESH_BYTES` (its name is
    added to ``oversize``): a mesh loader holds the whole mesh, several times over.
    """
    dirs = [d.resolve() for d in search_dirs]

    def allowed(candidate: Path) -> bool:
        if not candidate.is_file() or resolve_inside(candidate, roots) is None:
            return False
        if candidate.stat().st_size > MAX_MESH_BYTES:
            if oversize is not None and candidate.name not in oversize:
                oversize.append(candidate.name)
            return False
        return True

    def resolve(fname: str) -> str:
        name = str(fname).replace("\\", "/")
        scheme, sep, rest = name.partition("://")
        if not sep:
            rest, scheme = name, ""
        if scheme == "file" or (not scheme and rest.startswith("/")):
            absolute = Path(rest if rest.startswith("/") else "/" + rest)
            if allowed(absolute):
                return str(absolute.resolve())
            rest = rest.lstrip("/")
        parts = [p for p in rest.split("/") if p not in ("", ".")]
        for folder in dirs:
            for start in range(len(parts)):
                candidate = folder.joinpath(*parts[start:])
                if allowed(candidate):
                    return str(candidate.resolve())
        return ""

    def handler(fname: str = "", **_: Any) -> str:
        return resolve(fname)

    return handler


def _drop_missing_meshes(robot: Any, handler: Callable[..., str]) -> list[str]:
    """Remove visuals whose mesh file cannot be found; return their file names."""
    missing = []
    for link in robot.links:
        kept = []
        for visual in link.visuals:
            mesh = visual.geometry.mesh if visual.geometry is not None else None
            if mesh is not None and not handler(fname=mesh.filename):
                missing.append(str(mesh.filename))
                continue
            kept.append(visual)
        link.visuals = kept
        link.collisions = [
            c
            for c in link.collisions
            if c.geometry is None
            or c.geometry.mesh is None
            or handler(fname=c.geometry.mesh.filename)
        ]
    return missing


def load_urdf(
    source: Source,
    *,
    name: str | None = None,
    mesh_dir: str | os.PathLike[str] | None = None,
    load_meshes: bool = True,
) -> UrdfModel:
    """Load a URDF safely from a path or from bytes (an upload).

    Args:
        source: A file path, or the URDF's bytes.
        name: Name for messages (default: the path, or ``upload``).
        mesh_dir: Folder to look for meshes in. Default: the URDF's folder and its
            parents (files); none (bytes: an upload comes without its meshes).
        load_meshes: Load the visual meshes that were found (the viewer wants
            them; forward kinematics does not).

    Returns:
        The model, with notes on anything left out.

    Raises:
        UrdfError: Not XML, DOCTYPE/entities, not a URDF, too large, no joints, a
            loop, undefined links, non-finite numbers.
    """
    import yourdfpy

    data, label, path = _read_source(source, name)
    robot = _parse_robot(_safe_xml(data, label), label)
    _check_graph(robot, label)

    oversize: list[str] = []
    if mesh_dir is not None:
        base = Path(mesh_dir)
        handler = _mesh_resolver([base], [base], oversize)
    elif path is not None:
        # Looked up beside the URDF and a few parents up, but only ever taken from
        # below its own folder (its package, for <pkg>/urdf/) or a package root the
        # user named (ROS_PACKAGE_PATH).
        folder = path.resolve().parent
        dirs = [folder, *list(folder.parents)[:MESH_SEARCH_LEVELS], *package_roots()]
        handler = _mesh_resolver(dirs, urdf_roots(path), oversize)
    else:
        handler = _mesh_resolver([], [])

    notes = []
    missing = _drop_missing_meshes(robot, handler)
    if oversize:
        notes.append(
            f"{Path(label).name}: {len(oversize)} mesh file{'s' if len(oversize) > 1 else ''} "
            f"over the {MAX_MESH_BYTES // 2**20} MiB limit left out (first: {oversize[0]})"
        )
        missing = [m for m in missing if Path(m.replace("\\", "/")).name not in oversize]
    if missing:
        why = " (an upload comes without its mesh files)" if path is None and not mesh_dir else ""
        notes.append(
            f"{Path(label).name}: {len(missing)} mesh{'es' if len(missing) > 1 else ''} "
            f"not found{why}, left out (first: {missing[0]})"
        )
    try:
        model = yourdfpy.URDF(robot=robot, load_meshes=load_meshes, filename_handler=handler)
    except Exception as exc:
        if not load_meshes:
            raise UrdfError(f"not a valid URDF: {_one_line(exc)}", label) from None
        try:
            model = yourdfpy.URDF(robot=robot, load_meshes=False, filename_handler=handler)
        except Exception as exc2:
            raise UrdfError(f"not a valid URDF: {_one_line(exc2)}", label) from None
        notes.append(f"{Path(label).name}: meshes could not be read ({_one_line(exc)}), left out")
    return UrdfModel(urdf=model, source=label, path=path, notes=tuple(notes))


# --------------------------------------------------------------------------- the chain


@dataclass(frozen=True)
class _Graph:
    joints: dict[str, Any]
    children: dict[str, list[Any]]
    parent: dict[str, Any]
    order: dict[str, int]
    root: str


def _graph(robot: Any) -> _Graph:
    children: dict[str, list[Any]] = {link.name: [] for link in robot.links}
    parent: dict[str, Any] = {}
    for joint in robot.joints:
        children[joint.parent].append(joint)
        parent[joint.child] = joint
    root = next(link.name for link in robot.links if link.name not in parent)
    order = {joint.name: k for k, joint in enumerate(robot.joints)}
    return _Graph({j.name: j for j in robot.joints}, children, parent, order, root)


def _movable_depths(graph: _Graph) -> dict[str, int]:
    """Per link: the most movable joints (mimic ones included) on a path down from it."""
    depth: dict[str, int] = {}
    stack: list[tuple[str, bool]] = [(graph.root, False)]
    while stack:
        link, done = stack.pop()
        if done:
            depth[link] = max(
                (int(j.type in MOVABLE_TYPES) + depth[j.child] for j in graph.children[link]),
                default=0,
            )
            continue
        stack.append((link, True))
        stack.extend((j.child, False) for j in graph.children[link])
    return depth


def _default_path(graph: _Graph, base: str) -> tuple[list[Any], str]:
    """Joints from ``base`` down the arm, and why the descent stopped."""
    depth = _movable_depths(graph)
    path: list[Any] = []
    link = base
    while True:
        scored = sorted(
            (
                (int(j.type in MOVABLE_TYPES) + depth[j.child], -graph.order[j.name], j)
                for j in graph.children[link]
            ),
            key=lambda s: (s[0], s[1]),
            reverse=True,
        )
        live = [s for s in scored if s[0] > 0]
        if not live:
            return path, f"no movable joint below link {link!r}"
        if len(live) > 1 and live[0][0] == live[1][0]:
            names = ", ".join(repr(s[2].name) for s in live[:3])
            return path, f"link {link!r} branches into equal chains ({names}: a gripper's fingers?)"
        joint = live[0][2]
        if joint.mimic is not None:
            return path, f"joint {joint.name!r} mimics another joint"
        path.append(joint)
        link = joint.child


def _rigid_links(graph: _Graph, link: str) -> list[str]:
    """``link`` and every link attached to it below through fixed joints only."""
    out, stack = [], [link]
    while stack:
        current = stack.pop()
        out.append(current)
        stack.extend(
            j.child for j in reversed(graph.children[current]) if j.type not in MOVABLE_TYPES
        )
    return out


def _origin(joint: Any) -> np.ndarray:
    return np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)


def _pose_between(graph: _Graph, ancestor: str, link: str) -> np.ndarray:
    """Pose of ``link`` in ``ancestor`` through fixed joints (caller ensures they are)."""
    chain = []
    while link != ancestor:
        joint = graph.parent[link]
        chain.append(_origin(joint))
        link = joint.parent
    out = np.eye(4)
    for origin in reversed(chain):
        out = out @ origin
    return out


def _path_between(graph: _Graph, base: str, end: str, label: str) -> list[Any]:
    path = []
    link = end
    while link != base:
        joint = graph.parent.get(link)
        if joint is None:
            raise UrdfError(f"end link {end!r} is not below base link {base!r}", label)
        path.append(joint)
        link = joint.parent
    return path[::-1]


def _limits(joint: Any, jtype: JointType, notes: list[str]) -> tuple[float, float]:
    if joint.type == "continuous":
        return -math.pi, math.pi
    limit = joint.limit
    lower = None if limit is None or limit.lower is None else float(limit.lower)
    upper = None if limit is None or limit.upper is None else float(limit.upper)
    if lower is None or upper is None or not lower < upper:
        fallback = (-math.pi, math.pi) if jtype == "R" else DEFAULT_PRISMATIC_LIMITS
        unit = "rad" if jtype == "R" else "m"
        notes.append(
            f"joint {joint.name!r}: no usable limits, "
            f"taken as {fallback[0]:g}..{fallback[1]:g} {unit}"
        )
        return fallback
    return lower, upper


def _check_link(graph: _Graph, name: str, option: str, label: str) -> None:
    if name not in graph.children:
        known = sorted(graph.children)
        shown = ", ".join(known[:8]) + (" ..." if len(known) > 8 else "")
        raise UrdfError(f"{option}: no link {name!r} (links: {shown})", label)


def serial_chain(
    model: UrdfModel, *, base_link: str | None = None, end_link: str | None = None
) -> UrdfChain:
    """The serial chain of a loaded URDF (defaults: see the module docstring).

    Args:
        model: A model from :func:`load_urdf`.
        base_link: Link whose frame is the base frame (default: the root link).
        end_link: Last link of the chain (default: the arm's tool point, see above).

    Raises:
        UrdfError: Unknown links, an end link not below the base, a floating,
            planar or mimic joint on the path, or no movable joint on it.
    """
    robot, label = model.urdf.robot, model.source
    graph = _graph(robot)
    notes = list(model.notes)
    base = graph.root if base_link is None else base_link
    _check_link(graph, base, "--base-link", label)
    if end_link is None:
        path, why = _default_path(graph, base)
        movable = [j for j in path if j.type in MOVABLE_TYPES]
        if not movable:
            raise UrdfError(
                f"no serial chain below link {base!r} ({why}): choose --base-link/--end-link", label
            )
        last_child = movable[-1].child
        candidates = _rigid_links(graph, last_child)
        end = _farthest_along_axis(graph, movable[-1], last_child, candidates)
        notes.append(f"chain {base!r} -> {end!r}, {len(movable)} joints (stopped: {why})")
        path = _path_between(graph, base, end, label)
    else:
        _check_link(graph, end_link, "--end-link", label)
        end = end_link
        path = _path_between(graph, base, end, label)

    joints: list[ChainJoint] = []
    pending = np.eye(4)
    for joint in path:
        if joint.type in ("floating", "planar"):
            raise UrdfError(
                f"joint {joint.name!r} is {joint.type}: not a joint of a serial arm", label
            )
        pending = pending @ _origin(joint)
        if joint.type not in MOVABLE_TYPES:
            continue
        if joint.mimic is not None:
            raise UrdfError(
                f"joint {joint.name!r} mimics {joint.mimic.joint!r}: it cannot move alone; "
                "choose an end link before it",
                label,
            )
        jtype = MOVABLE_TYPES[joint.type]
        axis = _joint_axis_vector(joint)
        lower, upper = _limits(joint, jtype, notes)
        joints.append(
            ChainJoint(
                name=joint.name,
                type=jtype,
                urdf_type=joint.type,
                parent=joint.parent,
                child=joint.child,
                origin=_orthonormalised(pending, joint.name, label),
                axis=axis / np.linalg.norm(axis),
                lower=lower,
                upper=upper,
            )
        )
        pending = np.eye(4)
    if not joints:
        raise UrdfError(f"no movable joint between link {base!r} and link {end!r}", label)
    if len(joints) > MAX_CHAIN_JOINTS:
        raise UrdfError(f"{len(joints)} joints in the chain: at most {MAX_CHAIN_JOINTS}", label)
    return UrdfChain(
        name=model.name,
        source=label,
        base_link=base,
        end_link=end,
        joints=tuple(joints),
        end_offset=_orthonormalised(pending, end, label),
        model=model,
        notes=tuple(notes),
    )


def _orthonormalised(pose: np.ndarray, what: str, label: str) -> np.ndarray:
    rot = pose[:3, :3]
    if not np.all(np.isfinite(pose)) or np.abs(rot.T @ rot - np.eye(3)).max() > ROTATION_TOLERANCE:
        raise UrdfError(f"{what}: origin is not a rigid transform", label)
    return pose


def _farthest_along_axis(graph: _Graph, joint: Any, link: str, candidates: list[str]) -> str:
    """Of the rigid links, the one whose origin is farthest out along the last axis."""
    axis = _joint_axis_vector(joint)
    axis = axis / np.linalg.norm(axis)

    # The child link's frame is the joint frame moved by the joint (which keeps the axis).
    def is_leaf(name: str) -> bool:
        return not graph.children[name]

    best, best_reach = link, 0.0
    for name in candidates:
        reach = abs(float(_pose_between(graph, link, name)[:3, 3] @ axis))
        farther = reach > best_reach + TIE_DISTANCE
        tie_to_leaf = (
            abs(reach - best_reach) <= TIE_DISTANCE and is_leaf(name) and not is_leaf(best)
        )
        if farther or tie_to_leaf:
            best, best_reach = name, reach
    return best


def load_chain(
    source: Source,
    *,
    base_link: str | None = None,
    end_link: str | None = None,
    name: str | None = None,
    mesh_dir: str | os.PathLike[str] | None = None,
    load_meshes: bool = False,
) -> UrdfChain:
    """:func:`load_urdf` then :func:`serial_chain` (meshes off by default: kinematics only)."""
    model = load_urdf(source, name=name, mesh_dir=mesh_dir, load_meshes=load_meshes)
    return serial_chain(model, base_link=base_link, end_link=end_link)


# --------------------------------------------------------------------------- the model's DH


def model_identification(
    chain: UrdfChain,
    conv: Conventions,
    *,
    home: np.ndarray | Sequence[float] | None = None,
    nominal: DHTable | None = None,
    tracked_point: np.ndarray | None = None,
) -> Identification:
    """The DH table of a URDF chain: its exact axes through the identification's geometry.

    The same frames, conventions, warnings and nominal comparison as for measured
    axes; the axes are taken at ``home`` and the table is compensated by it, so it
    is in the URDF's own joint values. Frame n's origin is the foot of the end
    link origin on the last axis (of ``tracked_point`` when given, m, end link
    frame), as a recording of that point would place it.

    Args:
        chain: A chain from :func:`serial_chain`.
        conv: Conventions (:func:`identify.conventions.resolve_conventions`).
        home: Configuration to take the axes at (default: all zeros).
        nominal: A nominal table to follow and compare with.
        tracked_point: A point fixed in the end link (m).
    """
    q = np.zeros(chain.n) if home is None else np.asarray(home, dtype=float)
    if q.shape != (chain.n,):
        raise UrdfError(f"{q.size} joint values for a chain of {chain.n} joints", chain.source)
    axes = chain.joint_axes(q, tracked_point=tracked_point)
    ident = identify_axes(axes, conv, home=q, nominal=nominal, notes=chain.notes)
    return replace(ident, notes=(*ident.notes, f"model DH of {chain.source} at exact axes"))


__all__ = [
    "DEFAULT_PRISMATIC_LIMITS",
    "MAX_URDF_BYTES",
    "MESH_SEARCH_LEVELS",
    "MOVABLE_TYPES",
    "ChainJoint",
    "UrdfChain",
    "UrdfModel",
    "load_chain",
    "load_urdf",
    "model_identification",
    "serial_chain",
]
