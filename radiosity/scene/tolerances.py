"""Every numerical tolerance of the tool, in one place.

Lengths are relative to the scene's bounding-box diagonal unless a name says otherwise.
"""

#: hemicube eye and ray origins are lifted this far off their surface (times the scene diagonal)
SURFACE_OFFSET = 1e-5
#: near clipping plane of the hemicube (times the scene diagonal)
HEMICUBE_NEAR = 2e-5
#: an element whose hemicube or rays see at least this fraction of back faces is hidden (floor
#: under a box standing on it, a ceiling behind a panel that touches it)
HIDDEN_BACKFACE_FRACTION = 0.5
#: below this back-face fraction, back faces seen are cracks at T-junctions where two faces of a
#: solid meet (a pixel or two of a hemicube): the row is renormalized; above it they are the
#: black back of a one-sided surface, which absorbs
CRACK_BACKFACE_FRACTION = 0.01
#: an element whose row sums to less than this sees nothing at all: with a solid behind it (the
#: bottom of a box standing on the floor looks out of the room) it is hidden too
HIDDEN_EMPTY_ROW = 1e-6
#: a polygon edge this close to another surface's plane (times the scene diagonal) imprints its
#: line on that surface's mesh: furniture standing on a floor, a panel mounted 1 cm under a
#: ceiling, a mirror on a wall
CONTACT_DISTANCE = 2e-3
#: polygons: a vertex further than this from the polygon's plane (times its diameter) is non-planar
PLANARITY = 1e-4
#: polygons with an area below this (times diameter squared) are degenerate
DEGENERATE_AREA = 1e-9
#: largest aspect ratio (long / short side) of a quadrilateral patch or element
MAX_ASPECT = 2.0
#: reflectance at or above this is rejected (rho < 1 is required for a solvable system)
MAX_REFLECTANCE = 1.0
#: Gauss-Seidel gives up after this many sweeps and reports non-convergence
MAX_SWEEPS = 100_000
#: image emitters (radiosity.transport.image_emitters): a point or polygon within this fraction
#: of the scene's size of a reflector's plane lies in it (a coplanar mirror sees nothing of it)
IMAGE_PLANE = 1e-9
#: beam tracing (radiosity.transport.beams): a point this close to a plane (times the scene's
#: size) lies in it, and overlaps and pieces smaller than BEAM_SLIVER_AREA (times the window's
#: area) are slivers of shared edges and dropped
BEAM_PLANE_DISTANCE = 1e-9
BEAM_SLIVER_AREA = 1e-9
#: the envelope (radiosity.mesh.envelope): polygon corners closer than this (times the
#: scene diagonal) are one vertex, and a vertex this close to another polygon's edge cuts it
#: (a T-junction), so the two polygons join there
EDGE_WELD = 1e-7
#: a sensor grid point within this distance (times the scene diagonal) of a surface, after
#: the grid's lift off the surface it lies on (SURFACE_OFFSET), lies on it and is dropped (a
#: column's face through the lattice); below the lift, so a lattice on a floor stays
GRID_ON_SURFACE = 5e-6
#: a face whose normal is within this of a grid's (1 - cos) is the grid's own supporting surface
#: (the floor under a work plane at height 0), which the on-surface probe does not count
GRID_SUPPORT_COS = 1e-6
