"""The scene: its data model (`model`), the TOML reader (`load`, one table at a time: `table`),
the optional tables (`photons`, `medium`, `daylight_tables`), the material kinds (`materials`),
polygon predicates (`geometry`), mesh files (`meshfiles`), luminaire photometry (`photometry`),
models from other tools (`exchange`), the solve settings (`settings`), the errors users see
(`errors`) and every numerical tolerance (`tolerances`).

`load_scene` and `Scene` are imported on first use, so ``from radiosity.scene.errors import
InputError`` does not load the reader (numpy, shapely)."""

__all__ = ["Scene", "load_scene"]


def __getattr__(name):
    if name == "load_scene":
        from radiosity.scene.load import load_scene

        return load_scene
    if name == "Scene":
        from radiosity.scene.model import Scene

        return Scene
    raise AttributeError(f"module 'radiosity.scene' has no attribute {name!r}")
