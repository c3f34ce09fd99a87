"""MJCF models of the swimmers, filled in for a task at load time (sensor sites, domain), and
articulated swimmers replicated into schools: the three-link fish, or a user's own MJCF model of
a multi-link swimmer (:func:`load_swimmer` checks what such a model must provide)."""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from trailtrack.core.validation import ParameterError

MODELS_DIR = Path(__file__).parent

PAIR_HALF_WIDTH = 0.06
"""Half the spacing of the fish's left/right site pairs: the mid link's half width."""


def read_model(name: str) -> str:
    """The MJCF text of ``models/<name>``."""
    return (MODELS_DIR / name).read_text()


def unicycle_model(sensor_offsets: tuple[float, ...], timestep: float,
                   domain: tuple[float, float, float, float],
                   source: tuple[float, float]) -> str:
    """The unicycle's MJCF with one site per sensor (``sensor_0``, ...) at its body offset, the
    decision step as timestep, the floor spanning the flow ``domain`` (xmin, xmax, ymin, ymax)
    and the source marker at ``source``."""
    root = _completed("unicycle.xml", "unicycle", sensor_offsets, domain, source)
    root.find("option").set("timestep", repr(float(timestep)))
    return ElementTree.tostring(root, encoding="unicode")


def fish_model(sensor_offsets: tuple[float, ...], domain: tuple[float, float, float, float],
               source: tuple[float, float]) -> str:
    """The three-link fish's MJCF with one site per sensor (``sensor_0``, ...) on the mid
    link's axis at its body offset, beside each a left/right pair across the body
    (``sensor_0_left``, ``sensor_0_right``, :data:`PAIR_HALF_WIDTH` off the axis: where a
    transverse gradient is sensed as a difference across the body), the floor spanning
    ``domain`` and the source marker."""
    root = _completed("three_link_fish.xml", "mid", sensor_offsets, domain, source)
    body = root.find("./worldbody/body[@name='mid']")
    for i, offset in enumerate(sensor_offsets):
        for side, y in (("left", PAIR_HALF_WIDTH), ("right", -PAIR_HALF_WIDTH)):
            ElementTree.SubElement(body, "site", name=f"sensor_{i}_{side}", size="0.015",
                                   pos=f"{offset!r} {y!r} 0.06")
    return ElementTree.tostring(root, encoding="unicode")


def _completed(name: str, sensor_body: str, sensor_offsets, domain, source) -> ElementTree.Element:
    """The model ``name`` with its sensor sites on ``sensor_body`` and its domain placed."""
    root = ElementTree.fromstring(read_model(name))
    xmin, xmax, ymin, ymax = (float(v) for v in domain)
    cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    floor = root.find("./worldbody/geom[@name='floor']")
    floor.set("pos", f"{cx!r} {cy!r} {floor.get('pos').split()[2]}")
    floor.set("size", f"{0.5 * (xmax - xmin)!r} {0.5 * (ymax - ymin)!r} 0.1")
    root.find("./worldbody/site[@name='source']").set("pos", f"{source[0]!r} {source[1]!r} 0")
    # the overview sees the whole domain: height for a 45-degree vertical field of view
    height = 1.25 * max(0.5 * (ymax - ymin), 0.5 * (xmax - xmin) * 3 / 4) / 0.4142
    root.find("./worldbody/camera[@name='overview']").set("pos", f"{cx!r} {cy!r} {height!r}")
    body = root.find(f"./worldbody/body[@name='{sensor_body}']")
    for i, offset in enumerate(sensor_offsets):
        ElementTree.SubElement(body, "site", name=f"sensor_{i}", pos=f"{offset!r} 0 0.06")
    return root


def school_model(n_fish: int, sensor_offsets: tuple[float, ...],
                 domain: tuple[float, float, float, float], source: tuple[float, float]) -> str:
    """``n_fish`` independent copies of the three-link fish in one model (names prefixed
    ``fish<i>/``, in order, five joints and two actuators each), for batched rollouts; each
    carries the sensor sites ``fish<i>/sensor_<j>``. Contacts are off, so they never meet."""
    root = ElementTree.fromstring(fish_model(sensor_offsets, domain, source))
    world = root.find("worldbody")
    template = world.find("./body[@name='mid']")
    world.remove(template)
    for camera in template.findall("camera"):  # the overview camera shows them all
        template.remove(camera)
    actuators = root.find("actuator")
    motors = list(actuators)
    for motor in motors:
        actuators.remove(motor)
    for i in range(n_fish):
        fish = copy.deepcopy(template)
        for element in fish.iter():
            if "name" in element.attrib:
                element.set("name", f"fish{i}/{element.get('name')}")
        world.append(fish)
        for motor in motors:
            clone = copy.deepcopy(motor)
            clone.set("name", f"fish{i}/{motor.get('name')}")
            clone.set("joint", f"fish{i}/{motor.get('joint')}")
            actuators.append(clone)
    return ElementTree.tostring(root, encoding="unicode")


@dataclass(frozen=True)
class SwimmerModel:
    """An articulated swimmer that a school replicates (:func:`dynamics.school.evaluate_fish`):
    its MJCF file (None: the three-link fish), its root body (slide x, slide y, hinge heading;
    the body's origin is the swimmer's centre, which must reach the source), the site of the
    sensor its rule reads and the joints its gait drives, head to tail. Build one for a file
    with :func:`load_swimmer`, which checks it."""

    path: Path | None = None
    root: str = "mid"
    sensor_site: str = "sensor_0"
    joints: tuple[str, ...] = ("neck", "waist")

    def describe(self) -> dict:
        if self.path is None:
            return {"body": "three-link fish (models/three_link_fish.xml)"}
        return {"body": f"user model {self.path.name}", "model_file": str(self.path),
                "root": self.root, "sensor_site": self.sensor_site, "joints": list(self.joints)}

    def school(self, n: int, sensor_offset: float, domain: tuple[float, float, float, float],
               source: tuple[float, float]) -> mujoco.MjModel:
        """``n`` copies in one model, every name prefixed ``fish<i>/``, the sensor site moved to
        ``sensor_offset`` L ahead of the centre along the straight body's axis (on the body it
        belongs to); ``domain`` and ``source`` place the three-link fish's floor and marker."""
        if self.path is None:
            return mujoco.MjModel.from_xml_string(
                school_model(n, (sensor_offset,), domain, source))
        spec = _spec(self.path)
        for key in list(spec.keys):  # keyframes would not fit the school's state
            spec.delete(key)
        template = spec.copy()
        base, axis = _site_line(template.compile(), self.root, self.sensor_site)
        template.site(self.sensor_site).pos = base + sensor_offset * axis
        spec.delete(spec.body(self.root))  # with the actuators on its joints
        for i in range(n):
            spec.worldbody.add_frame().attach_body(template.copy().body(self.root),
                                                   f"fish{i}/", "")
        spec.dedup_assets()
        return spec.compile()


THREE_LINK_FISH = SwimmerModel()


def load_swimmer(path: str | Path, sensor_site: str, joints: tuple[str, ...]) -> SwimmerModel:
    """A user's MJCF model of a multi-link swimmer, checked (see :func:`check_swimmer`), with
    the site of its sensor and the joints its gait drives, from head to tail."""
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"no swimmer model file {path}")
    joints = tuple(joints)
    spec = _spec(path)
    try:
        model = spec.compile()
    except ValueError as error:
        raise ParameterError(f"cannot compile the swimmer model {path}: {error}") from None
    root = check_swimmer(model, sensor_site, joints)
    return SwimmerModel(path.resolve(), root, sensor_site, joints)


def check_swimmer(model: mujoco.MjModel, sensor_site: str, joints: tuple[str, ...]) -> str:
    """Check that ``model`` is a swimmer trailtrack can replicate, drive and push through the
    water, and return its root body's name. It must have:

    - gravity off and MuJoCo's own fluid model off (``<option gravity="0 0 0" density="0"
      viscosity="0">``: the water's forces are trailtrack's, see :mod:`swimmer.fish`), and no
      contacts between copies (``<flag contact="disable"/>``, or contype = conaffinity = 0);
    - one named, unrotated root body in the world whose first three joints are a slide along
      x, a slide along y and a hinge about z (the heading), as in ``three_link_fish.xml``;
    - the site ``sensor_site`` on the swimmer;
    - the ``joints``, hinges about z on the swimmer listed from head to tail, each bending
      the body to its left for a positive angle (axis ``0 0 1`` if the links it moves are
      ahead of it, ``0 0 -1`` if behind), each driven by one position actuator;
    - ellipsoid fluid geoms (``fluidshape="ellipsoid"``, a density: the body's mass), all on
      the swimmer.
    """
    opt = model.opt
    if np.any(opt.gravity != 0):
        raise ParameterError('the swimmer model must switch gravity off (<option gravity="0 0 '
                             '0">): the swimmer is neutrally buoyant')
    if opt.density or opt.viscosity:
        raise ParameterError('the swimmer model must switch MuJoCo\'s fluid model off (<option '
                             'density="0" viscosity="0">): trailtrack applies the water\'s '
                             'forces itself, from the local flow')
    site = _named(model, mujoco.mjtObj.mjOBJ_SITE, "site", sensor_site, model.nsite)
    root = int(model.body_rootid[model.site_bodyid[site]])
    if root == 0:
        raise ParameterError(f"the sensor site {sensor_site!r} is on the world body, not on "
                             "the swimmer")
    name = model.body(root).name
    if not name:
        raise ParameterError("the swimmer's root body needs a name")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)  # the reference pose: straight, at the origin
    slide, hinge = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE
    first = int(model.body_jntadr[root])
    kinds = list(model.jnt_type[first:first + 3]) if model.body_jntnum[root] >= 3 else []
    if (kinds != [slide, slide, hinge] or not np.allclose(data.xaxis[first:first + 3], np.eye(3))
            or not np.allclose(model.body_quat[root], [1, 0, 0, 0])):
        raise ParameterError(f"the swimmer's root body {name!r} must be unrotated and have, as "
                             "its first joints, a slide along x, a slide along y and a hinge "
                             "about z (the heading), as in three_link_fish.xml")
    fluid = np.asarray(model.geom_fluid).reshape(model.ngeom, -1)[:, 0] > 0
    on_swimmer = model.body_rootid[model.geom_bodyid] == root
    if not (fluid & on_swimmer).any():
        raise ParameterError(f"no geom of the swimmer {name!r} interacts with the water: give "
                             'its geoms fluidshape="ellipsoid" (and a density)')
    if (fluid & ~on_swimmer).any():
        stray = model.geom(int(np.flatnonzero(fluid & ~on_swimmer)[0]))
        raise ParameterError(f"geom {stray.name or stray.id!r} is not on the swimmer "
                             f"{name!r} but has a fluidshape: only the swimmer's geoms may")
    touching = (model.geom_contype[on_swimmer] | model.geom_conaffinity[on_swimmer]).any()
    if touching and not opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT:
        raise ParameterError('copies of the swimmer share one model: disable contacts (<flag '
                             'contact="disable"/>) or give its geoms contype="0" '
                             'conaffinity="0"')
    if not joints or len(set(joints)) != len(joints):
        raise ParameterError(f"name the gait's joints, each once, head to tail (got "
                             f"{', '.join(joints) or 'none'})")
    ids = [_named(model, mujoco.mjtObj.mjOBJ_JOINT, "joint", j, model.njnt) for j in joints]
    rotation, origin = data.xmat[root].reshape(3, 3), data.xpos[root]
    along = []
    for joint, j in zip(joints, ids, strict=True):
        body = int(model.jnt_bodyid[j])
        if (model.jnt_type[j] != hinge or model.body_rootid[body] != root
                or first <= j < first + 3 or abs(abs(data.xaxis[j, 2]) - 1) > 1e-9):
            raise ParameterError(f"joint {joint!r} must be a hinge about z between two links "
                                 f"of the swimmer {name!r}")
        anchor = (rotation.T @ (data.xanchor[j] - origin))[0]
        ahead = (rotation.T @ (data.subtree_com[body] - origin))[0] - anchor
        if data.xaxis[j, 2] * ahead <= 0:
            raise ParameterError(f"a positive angle of joint {joint!r} must bend the body to "
                                 'its left: give it axis="0 0 1" if the links it moves are '
                                 'ahead of it, axis="0 0 -1" if they are behind it')
        along.append(anchor)
    if np.any(np.diff(along) >= 0):
        raise ParameterError("list the joints from head to tail (their positions along the "
                             "body: " + ", ".join(f"{j} {x:+.3g}" for j, x in
                                                  zip(joints, along, strict=True)) + ")")
    joint_servos(model, np.array(ids))
    return name


def joint_servos(model: mujoco.MjModel, joints: np.ndarray) -> np.ndarray:
    """The position actuator of each joint id in ``joints`` (any shape), as an array of the
    same shape; a clear error for a joint without exactly one."""
    servo = ((model.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT)
             & (model.actuator_biastype == mujoco.mjtBias.mjBIAS_AFFINE)
             & (model.actuator_gainprm[:, 0] > 0) & (model.actuator_biasprm[:, 1] < 0))
    owner = {}
    for a in np.flatnonzero(servo):
        owner.setdefault(int(model.actuator_trnid[a, 0]), []).append(int(a))
    out = np.empty(np.shape(joints), np.int64)
    for index, j in np.ndenumerate(joints):
        found = owner.get(int(j), [])
        if len(found) != 1:
            raise ParameterError(f"joint {model.joint(int(j)).name!r} needs one position "
                                 f"actuator (<position joint=... kp=...>; it has {len(found)})")
        out[index] = found[0]
    return out


def _spec(path: Path) -> mujoco.MjSpec:
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as error:
        raise ParameterError(f"cannot read the swimmer model {path}: {error}") from None


def _named(model: mujoco.MjModel, kind: mujoco.mjtObj, label: str, name: str, n: int) -> int:
    """The id of the ``label`` called ``name``; a clear error listing the names if none."""
    i = mujoco.mj_name2id(model, kind, name)
    if i < 0:
        names = [mujoco.mj_id2name(model, kind, k) for k in range(n)]
        raise ParameterError(f"the swimmer model has no {label} {name!r}; its {label}s: "
                             f"{', '.join(x for x in names if x) or 'none'}")
    return i


def _site_line(model: mujoco.MjModel, root: str, site: str) -> tuple[np.ndarray, np.ndarray]:
    """Where the site sits at offset 0 and the direction of growing offset, in the frame of
    the site's body: points on the straight body's axis, beside it as far as the site is."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    r, s = model.body(root).id, model.site(site).id
    b = model.site_bodyid[s]
    to_root, to_body = data.xmat[r].reshape(3, 3), data.xmat[b].reshape(3, 3)
    beside = to_root.T @ (data.site_xpos[s] - data.xpos[r])
    base = data.xpos[r] + to_root @ np.array([0.0, beside[1], beside[2]])
    return to_body.T @ (base - data.xpos[b]), to_body.T @ to_root[:, 0]
