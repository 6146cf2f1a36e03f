"""Hierarchical radiosity with clustering: the transport for large scenes.

Hanrahan, Salzman and Aupperle's links (1991) between a hierarchy of the mesh's elements and of
clusters of its polygons (Smits, Arvo and Greenberg 1994; Sillion 1995), instead of a form-factor
row from every element to every patch. One concept per module:

- ``tree``: the nodes as flat arrays: each polygon's elements a quadtree, the polygons a binary
  BVH of clusters (surface-area heuristic), sample points, parallelogram outlines, the clusters'
  half-axis areas (their members' normals);
- ``kernels``: the form factor of a link (Lambert's exact point-to-polygon law to elements and
  blocks, discs for larger sources and clusters), the oracle, the splitting of links (compiled);
- ``links``: links as growable arrays (int32 receiver, int32 source, float32 factors, uint8
  visibility), by kind;
- ``visibility``: Embree shadow rays between the nodes' sample points (through clear panes);
- ``refine``: the refinement from the root linked to itself, and again after each solve;
- ``closure``: each element's own rays: the hidden ones, and what its factors must sum to;
- ``solve``: gather, push, pull (Jacobi with the ambient correction), and the balance of the
  links' rows and columns to the closures;
- ``specular``: links by way of planar mirrors and panes (the tree's mirror images);
- ``memory``: the estimate the guard refuses by, and the choice of ``transport = "auto"``;
- ``transport``: `solve_hierarchy`, one mesh's rounds of refinement and solves (what a zone of
  a building calls with its own mesh and the light reaching it from outside in the first shot);
- ``stage``: the two pipeline stages (the elements' rays in place of the rows, the solve).
"""
