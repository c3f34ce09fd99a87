"""trailtrack: blind swimmers that follow hydrodynamic trails to their source.

Importing the package registers its Gymnasium environments (``trailtrack/BODY-FIELD-v0``,
:data:`GYMNASIUM_IDS`; made by :mod:`trailtrack.tasks.gym`), so that after ``import
trailtrack`` a call ``gymnasium.make("trailtrack/Unicycle-TravelingWave-v0")`` works. Where
Gymnasium is not loaded yet, they are registered the moment it is, so that commands which never
use it (``trailtrack evaluate``) do not pay for importing it.
"""

import importlib.abc
import importlib.util
import sys

GYMNASIUM_IDS: dict[str, tuple[str, str]] = {
    f"trailtrack/{body}-{field}-v0": (body.lower(), task)
    for body in ("Unicycle", "Fish")
    for field, task in (("TravelingWave", "traveling_wave"), ("LaminarPlume", "laminar_plume"),
                        ("TurbulentPlume", "turbulent_plume"),
                        ("TurbulentPlumePlumetracknets", "turbulent_plume_plumetracknets"),
                        ("Wake", "wake"))
}
"""Every registered Gymnasium id and the suite's ``(domain_name, task_name)`` it makes: the
tasks that load from the package's data (but uniform flow, whose readings, zero everywhere,
the observations cannot be compressed by); ``Wake`` takes any wake by ``wake=``."""


def register_envs() -> None:
    """Register :data:`GYMNASIUM_IDS` with Gymnasium (done on import)."""
    import gymnasium

    for env_id, (domain, task) in GYMNASIUM_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point="trailtrack.tasks.gym:make_registered",
                               kwargs={"domain_name": domain, "task_name": task})


class _RegisterOnImport(importlib.abc.MetaPathFinder):
    """Finds Gymnasium once, as the other finders would, and registers the environments as soon
    as it has loaded."""

    def find_spec(self, name, path, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.loader is not None:
            spec.loader = _ThenRegister(spec.loader)
        return spec


class _ThenRegister(importlib.abc.Loader):
    """A module loader that registers the environments after loading the module, then steps
    aside (the module keeps its own loader)."""

    def __init__(self, loader: importlib.abc.Loader) -> None:
        self.loader = loader

    def __getattr__(self, name: str):
        return getattr(self.loader, name)

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module) -> None:
        module.__loader__ = module.__spec__.loader = self.loader
        self.loader.exec_module(module)
        register_envs()


if "gymnasium" in sys.modules:
    register_envs()
else:
    sys.meta_path.insert(0, _RegisterOnImport())
