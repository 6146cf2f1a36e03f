"""IFC test files made with ifcopenshell's API (no file is checked in): a room of four walls, two
slabs, a window in an opening of the south wall, and an IfcSpace (`write_room_ifc`); a two-storey
house after ArchiCAD's AC20-FZK-Haus, the slab between its storeys filed under the upper one
(`write_house_ifc`)."""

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


# ---------------------------------------------------------------------------------------------
# A two-storey house after the public ArchiCAD sample AC20-FZK-Haus (IFC4): storeys
# "Erdgeschoss" and "Dachgeschoss", the slab between them filed under the upper storey, a
# pitched roof (an IfcRoof of two IfcSlab parts), windows as IfcWindow, an IfcSpace per storey.

#: the ground floor's room, metres: x 0..5, y 0..4, z 0..2.7; walls 0.2 m thick around it
HOUSE_INSIDE = (5.0, 4.0, 2.7)
#: the slab between the storeys (z 2.7..2.9), filed under "Dachgeschoss" (elevation 2.9)
HOUSE_SLAB = (2.7, 2.9)
#: the ground floor's south window (and its opening), x 1..2.5, z 1.0..2.2 in the wall y = -0.2..0
HOUSE_WINDOW = (1.0, 2.5, 1.0, 2.2)
#: the attic: knee walls 0.5 m high on the slab, roof pitch 45 degrees, the ridge along x at y = 2
HOUSE_KNEE, HOUSE_RIDGE_Z = 3.4, 5.6
#: the hole left in the south roof pitch by ``roof="hole"``, x 2..3 from eave to ridge; the
#: opening ``roof="opening"|"skylight"`` cuts there, x 2..3 and 1..2 m up the pitch (local y)
ROOF_GAP = (2.0, 3.0)


def _frame(origin, x_axis, y_axis):
    """4 x 4 placement: local x, y (unit, orthogonal) and z = x cross y at ``origin``."""
    x, y = np.asarray(x_axis, float), np.asarray(y_axis, float)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, np.cross(x, y), origin
    return m


def new_model(project_name: str, building_name: str):
    """(file, body context, building): an IFC4 file with a project, SI units, a model context and
    its body context, a site and a building (the storeys are the caller's). Also used by
    benchmarks/ifc_house.py."""
    from ifcopenshell.api import run

    f = run("project.create_file", version="IFC4")
    project = run("root.create_entity", f, ifc_class="IfcProject", name=project_name)
    run("unit.assign_unit", f)
    model = run("context.add_context", f, context_type="Model")
    body = run("context.add_context", f, context_type="Model", context_identifier="Body",
               target_view="MODEL_VIEW", parent=model)
    site = run("root.create_entity", f, ifc_class="IfcSite", name="Site")
    bldg = run("root.create_entity", f, ifc_class="IfcBuilding", name=building_name)
    run("aggregate.assign_object", f, relating_object=project, products=[site])
    run("aggregate.assign_object", f, relating_object=site, products=[bldg])
    return f, body, bldg


def write_house_ifc(path, *, ground_window="pane", roof="closed", north_wall_storey="Erdgeschoss",
                    slab_storey="Dachgeschoss", between_slab=True, wall_colour=(0.6, 0.6, 0.6)):
    """Write the house; returns the path.

    ground_window : "pane" (an IfcWindow of transparency 0.8 in an IfcOpeningElement), "opening"
        (the opening alone, no filling: the model says the wall is open there) or None (no window)
    roof : "closed", "hole" (a 1 m slot in the south pitch, eave to ridge, that no opening
        element declares), "opening" (an IfcOpeningElement through the south pitch, no filling)
        or "skylight" (that opening filled by an IfcWindow)
    north_wall_storey, slab_storey : the storey the ground floor's north wall and the slab
        between the storeys are filed under (as AC20-FZK-Haus does, the slab goes with the upper one)
    between_slab : False leaves the slab between the storeys out of the model altogether
    """
    from ifcopenshell.api import run

    f, body, bldg = new_model("FZK-Haus test", "FZK-Haus")
    storeys = {}
    for name, z in (("Erdgeschoss", 0.0), ("Dachgeschoss", HOUSE_SLAB[1])):
        st = run("root.create_entity", f, ifc_class="IfcBuildingStorey", name=name)
        st.Elevation = z
        run("geometry.edit_object_placement", f, product=st, matrix=_placement(0, 0, z))
        run("aggregate.assign_object", f, relating_object=bldg, products=[st])
        storeys[name] = st

    def styled(rep, colour, transparency=0.0):
        style = run("style.add_style", f, name=f"style-{len(f.by_type('IfcSurfaceStyle'))}")
        run("style.add_surface_style", f, style=style, ifc_class="IfcSurfaceStyleShading", attributes={
            "SurfaceColour": {"Name": None, "Red": colour[0], "Green": colour[1], "Blue": colour[2]},
            "Transparency": transparency})
        run("style.assign_representation_styles", f, shape_representation=rep, styles=[style])

    def product(cls, name, rep, matrix, storey=None, **attrs):
        p = run("root.create_entity", f, ifc_class=cls, name=name, **attrs)
        run("geometry.assign_representation", f, product=p, representation=rep)
        run("geometry.edit_object_placement", f, product=p, matrix=matrix)
        if storey is not None:
            run("spatial.assign_container", f, relating_structure=storeys[storey], products=[p])
        return p

    def wall(name, x, y, z, rot, length, height, storey):
        rep = run("geometry.add_wall_representation", f, context=body, length=length, height=height, thickness=0.2)
        styled(rep, wall_colour)
        return product("IfcWall", name, rep, _placement(x, y, z, rot), storey)

    def opening_in(host, name, rep, matrix, filling=None):
        op = run("root.create_entity", f, ifc_class="IfcOpeningElement", name=name)
        run("geometry.assign_representation", f, product=op, representation=rep)
        run("geometry.edit_object_placement", f, product=op, matrix=matrix)
        run("feature.add_feature", f, feature=op, element=host)
        if filling is not None:
            run("feature.add_filling", f, opening=op, element=filling)

    X, Y, Z = HOUSE_INSIDE
    # ground floor: walls to the slab's underside, the floor slab, the room
    walls = {}
    for name, x, y, rot, length in (("EG South", -0.2, -0.2, 0, X + 0.4), ("EG North", -0.2, Y, 0, X + 0.4),
                                    ("EG West", 0.0, 0.0, 90, Y), ("EG East", X + 0.2, 0.0, 90, Y)):
        storey = north_wall_storey if name == "EG North" else "Erdgeschoss"
        walls[name] = wall(name, x, y, 0.0, rot, length, Z, storey)
    outline = [(-0.2, -0.2), (X + 0.2, -0.2), (X + 0.2, Y + 0.2), (-0.2, Y + 0.2)]
    slabs = [("EG Bodenplatte", -0.2, "Erdgeschoss")] + ([("DG Decke", HOUSE_SLAB[0], slab_storey)] if between_slab else [])
    for name, z, storey in slabs:
        rep = run("geometry.add_slab_representation", f, context=body, depth=HOUSE_SLAB[1] - HOUSE_SLAB[0], polyline=outline)
        styled(rep, (0.5, 0.5, 0.5))
        product("IfcSlab", name, rep, _placement(0, 0, z), storey, predefined_type="FLOOR")
    if ground_window is not None:
        x0, x1, z0, z1 = HOUSE_WINDOW
        rep = run("geometry.add_wall_representation", f, context=body, length=x1 - x0, height=z1 - z0, thickness=0.4)
        pane = None
        if ground_window == "pane":
            prep = run("geometry.add_wall_representation", f, context=body, length=x1 - x0, height=z1 - z0, thickness=0.01)
            styled(prep, (0.8, 0.9, 0.9), 0.8)
            pane = product("IfcWindow", "EG Fenster", prep, _placement(x0, -0.105, z0), "Erdgeschoss")
        opening_in(walls["EG South"], "EG Fensteroeffnung", rep, _placement(x0, -0.3, z0), pane)
    rep = run("geometry.add_slab_representation", f, context=body, depth=Z, polyline=[(0, 0), (X, 0), (X, Y), (0, Y)])
    space = product("IfcSpace", "Wohnen", rep, _placement(0, 0, 0))
    run("aggregate.assign_object", f, relating_object=storeys["Erdgeschoss"], products=[space])

    # attic: knee walls, gables (pentagons in the y-z plane, 0.2 m thick along x), the roof
    z_floor = HOUSE_SLAB[1]
    for name, y in (("DG Kniestock Sued", -0.2), ("DG Kniestock Nord", Y)):
        wall(name, -0.2, y, z_floor, 0, X + 0.4, HOUSE_KNEE - z_floor, "Dachgeschoss")
    gable = [(-0.2, z_floor), (Y + 0.2, z_floor), (Y + 0.2, HOUSE_KNEE), (Y / 2, HOUSE_RIDGE_Z), (-0.2, HOUSE_KNEE)]
    gables = {}
    for name, x in (("DG Giebel West", -0.2), ("DG Giebel Ost", X)):
        rep = run("geometry.add_slab_representation", f, context=body, depth=0.2, polyline=gable)
        styled(rep, wall_colour)
        gables[name] = product("IfcWall", name, rep, _frame((x, 0, 0), (0, 1, 0), (0, 0, 1)), "Dachgeschoss")
    # a window in the east gable, y 1.5..2.5, z 3.3..4.1
    rep = run("geometry.add_slab_representation", f, context=body, depth=0.4,
              polyline=[(1.5, 3.3), (2.5, 3.3), (2.5, 4.1), (1.5, 4.1)])
    prep = run("geometry.add_slab_representation", f, context=body, depth=0.01,
               polyline=[(1.5, 3.3), (2.5, 3.3), (2.5, 4.1), (1.5, 4.1)])
    styled(prep, (0.8, 0.9, 0.9), 0.8)
    pane = product("IfcWindow", "DG Giebelfenster", prep, _frame((X + 0.095, 0, 0), (0, 1, 0), (0, 0, 1)), "Dachgeschoss")
    opening_in(gables["DG Giebel Ost"], "DG Giebeloeffnung", rep, _frame((X - 0.1, 0, 0), (0, 1, 0), (0, 0, 1)), pane)
    roof_entity = run("root.create_entity", f, ifc_class="IfcRoof", name="Dach", predefined_type="GABLE_ROOF")
    run("spatial.assign_container", f, relating_structure=storeys["Dachgeschoss"], products=[roof_entity])
    c = s = np.sqrt(0.5)
    pitch = (HOUSE_RIDGE_Z - HOUSE_KNEE) / s  # along the slope from the eave line to the ridge
    parts = []
    south = _frame((0, -0.2, HOUSE_KNEE), (1, 0, 0), (0, c, s))
    north = _frame((0, Y + 0.2, HOUSE_KNEE), (-1, 0, 0), (0, -c, s))
    g0, g1 = ROOF_GAP
    pieces = [("Dach Sued", south, [(-0.4, -0.3), (X + 0.4, -0.3), (X + 0.4, pitch), (-0.4, pitch)]),
              ("Dach Nord", north, [(-X - 0.4, -0.3), (0.4, -0.3), (0.4, pitch), (-X - 0.4, pitch)])]
    if roof == "hole":  # the south pitch in two pieces with a slot between them: a real hole
        pieces[0:1] = [("Dach Sued West", south, [(-0.4, -0.3), (g0, -0.3), (g0, pitch), (-0.4, pitch)]),
                       ("Dach Sued Ost", south, [(g1, -0.3), (X + 0.4, -0.3), (X + 0.4, pitch), (g1, pitch)])]
    for name, frame, poly in pieces:
        rep = run("geometry.add_slab_representation", f, context=body, depth=0.2, polyline=poly)
        styled(rep, (0.5, 0.3, 0.25))
        parts.append(product("IfcSlab", name, rep, frame, predefined_type="ROOF"))
    run("aggregate.assign_object", f, relating_object=roof_entity, products=parts)
    if roof in ("opening", "skylight"):
        rect = [(g0, 1.0), (g1, 1.0), (g1, 2.0), (g0, 2.0)]
        rep = run("geometry.add_slab_representation", f, context=body, depth=0.6, polyline=rect)
        lifted = south.copy()
        lifted[:3, 3] -= 0.2 * south[:3, 2]
        pane = None
        if roof == "skylight":
            prep = run("geometry.add_slab_representation", f, context=body, depth=0.01, polyline=rect)
            styled(prep, (0.8, 0.9, 0.9), 0.8)
            mid = south.copy()
            mid[:3, 3] += 0.095 * south[:3, 2]
            pane = product("IfcWindow", "Dachflaechenfenster", prep, mid, "Dachgeschoss")
        opening_in(parts[0], "Dachoeffnung", rep, lifted, pane)
    attic = [(0, z_floor), (Y, z_floor), (Y, HOUSE_KNEE + 0.2), (Y / 2, HOUSE_RIDGE_Z), (0, HOUSE_KNEE + 0.2)]
    rep = run("geometry.add_slab_representation", f, context=body, depth=X, polyline=attic)
    space = product("IfcSpace", "Dachraum", rep, _frame((0, 0, 0), (0, 1, 0), (0, 0, 1)))
    run("aggregate.assign_object", f, relating_object=storeys["Dachgeschoss"], products=[space])
    f.write(str(path))
    return path
