"""MJCF models of the swimmers, filled in for a task at load time (sensor sites, domain)."""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ElementTree
from pathlib import Path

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
