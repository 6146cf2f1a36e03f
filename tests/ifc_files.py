"""IFC test files made with ifcopenshell's API (no file is checked in): a room of four walls, two
slabs, a window in an opening of the south wall, and an IfcSpace."""

from __future__ import annotations

import numpy as np

#: the room's inside, metres: x 0..5, y 0..4, z 0..3; walls and slabs 0.2 m thick around it
INSIDE = (5.0, 4.0, 3.0)
#: the window (and its opening) in the south wall (y = -0.2..0): x 1..2.5, z 1..2.2
WINDOW = (1.0, 2.5, 1.0, 2.2)


def _placement(x, y, z, rot_deg=0.0):
    c, s = np.cos(np.radians(rot_deg)), np.sin(np.radians(rot_deg))
    m = np.eye(4)
    m[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    m[:3, 3] = [x, y, z]
    return m


def write_room_ifc(path, *, wall_colour=(0.6, 0.5, 0.4), glass_transparency=0.8, with_space=True):
    """Write the room; returns the path. Walls carry the IFC material 'Concrete' and a surface
    style of ``wall_colour``; slabs the material 'Screed' and no style; the window a style of
    ``glass_transparency``."""
    import ifcopenshell.api
    from ifcopenshell.api import run

    f = run("project.create_file", version="IFC4")
    project = run("root.create_entity", f, ifc_class="IfcProject", name="Room test")
    run("unit.assign_unit", f)
    model = run("context.add_context", f, context_type="Model")
    body = run("context.add_context", f, context_type="Model", context_identifier="Body",
               target_view="MODEL_VIEW", parent=model)
    site = run("root.create_entity", f, ifc_class="IfcSite", name="Site")
    bldg = run("root.create_entity", f, ifc_class="IfcBuilding", name="Building")
    storey = run("root.create_entity", f, ifc_class="IfcBuildingStorey", name="Ground floor")
    run("aggregate.assign_object", f, relating_object=project, products=[site])
    run("aggregate.assign_object", f, relating_object=site, products=[bldg])
    run("aggregate.assign_object", f, relating_object=bldg, products=[storey])

    def styled(rep, colour, transparency=0.0):
        style = run("style.add_style", f, name=f"style-{len(f.by_type('IfcSurfaceStyle'))}")
        run("style.add_surface_style", f, style=style, ifc_class="IfcSurfaceStyleShading", attributes={
            "SurfaceColour": {"Name": None, "Red": colour[0], "Green": colour[1], "Blue": colour[2]},
            "Transparency": transparency})
        run("style.assign_representation_styles", f, shape_representation=rep, styles=[style])

    def product(cls, name, rep, matrix):
        p = run("root.create_entity", f, ifc_class=cls, name=name)
        run("geometry.assign_representation", f, product=p, representation=rep)
        run("geometry.edit_object_placement", f, product=p, matrix=matrix)
        run("spatial.assign_container", f, relating_structure=storey, products=[p])
        return p

    concrete = run("material.add_material", f, name="Concrete")
    screed = run("material.add_material", f, name="Screed")
    X, Y, Z = INSIDE
    walls = []
    # butt joints: the south and north walls run the full length, west and east between them
    for name, x, y, rot, length in (("South", -0.2, -0.2, 0, X + 0.4), ("North", -0.2, Y, 0, X + 0.4),
                                    ("West", 0.0, 0.0, 90, Y), ("East", X + 0.2, 0.0, 90, Y)):
        rep = run("geometry.add_wall_representation", f, context=body, length=length, height=Z, thickness=0.2)
        styled(rep, wall_colour)
        w = product("IfcWall", name, rep, _placement(x, y, 0, rot))
        run("material.assign_material", f, products=[w], material=concrete)
        walls.append(w)
    for name, z in (("Floor slab", -0.2), ("Roof slab", Z)):
        rep = run("geometry.add_slab_representation", f, context=body, depth=0.2,
                  polyline=[(-0.2, -0.2), (X + 0.2, -0.2), (X + 0.2, Y + 0.2), (-0.2, Y + 0.2)])
        s = product("IfcSlab", name, rep, _placement(0, 0, z))
        run("material.assign_material", f, products=[s], material=screed)
    x0, x1, z0, z1 = WINDOW
    rep = run("geometry.add_wall_representation", f, context=body, length=x1 - x0, height=z1 - z0, thickness=0.4)
    opening = run("root.create_entity", f, ifc_class="IfcOpeningElement", name="Window opening")
    run("geometry.assign_representation", f, product=opening, representation=rep)
    run("geometry.edit_object_placement", f, product=opening, matrix=_placement(x0, -0.3, z0))
    run("feature.add_feature", f, feature=opening, element=walls[0])
    rep = run("geometry.add_wall_representation", f, context=body, length=x1 - x0, height=z1 - z0, thickness=0.01)
    styled(rep, (0.8, 0.9, 0.9), glass_transparency)
    window = product("IfcWindow", "Window", rep, _placement(x0, -0.105, z0))
    run("feature.add_filling", f, opening=opening, element=window)
    if with_space:
        rep = run("geometry.add_slab_representation", f, context=body, depth=Z,
                  polyline=[(0, 0), (X, 0), (X, Y), (0, Y)])
        space = run("root.create_entity", f, ifc_class="IfcSpace", name="Office 1")
        run("geometry.assign_representation", f, product=space, representation=rep)
        run("geometry.edit_object_placement", f, product=space, matrix=_placement(0, 0, 0))
        run("aggregate.assign_object", f, relating_object=storey, products=[space])
    f.write(str(path))
    return path
