#!/usr/bin/python3
"""blockMeshDict of a vertical pipe along z as a 5-block O-grid (shared by the tutorials).

    block_mesh_dict(radius, length, n_square, n_radial, n_z, square_fraction, inner_bulge,
                    header_text, length_label="length", comment_number=fmt) -> str

Layout (seen from above): a central square block (half-side square_fraction * R, its edges
bulged outwards to arcs through inner_bulge * a on the axes; 1 = straight) and four arc blocks
(east, north, west, south) between the square and the wall. Cells: n_square x n_square in the
square, n_radial x n_square in each arc block, n_z along z; 2 n_radial + n_square across and
4 n_square around the wall.

The wall is 4 n_square flat faces. Their vertices sit on a circle of radius
Rv = R sqrt(2 pi / (n sin(2 pi / n))), n = 4 n_square, so the mesh cross-section equals pi R^2
(the DEM cylinder's) instead of the smaller area of an inscribed polygon.
Patches: inlet (z = 0), outlet (z = length), wall. Plain numbers only (no #calc).

The comment block after the header quotes the pipe (D, length, square half-side, R):
length_label names the length there ("length", or "H =" in the fluidised bed's dictionary) and
comment_number formats those four numbers (the fluidised bed's uses "%g"). Neither changes the mesh.
"""
import math


def fmt(x):
    return ("%.9g" % x).replace("e-0", "e-")


def wall_vertex_radius(radius, n_square):
    n_theta = 4 * n_square
    return radius * math.sqrt(2.0 * math.pi / (n_theta * math.sin(2.0 * math.pi / n_theta)))


def block_mesh_dict(radius, length, n_square, n_radial, n_z, square_fraction, inner_bulge, header_text,
                    length_label="length", comment_number=fmt):
    R = radius
    n_theta = 4 * n_square
    Rv = wall_vertex_radius(R, n_square)
    a = square_fraction * R
    c = Rv / math.sqrt(2.0)
    corners = [(a, a), (-a, a), (-a, -a), (a, -a)]
    outer = [(c, c), (-c, c), (-c, -c), (c, -c)]
    pts = [(x, y, z) for z in (0.0, length) for (x, y) in corners + outer]
    nc = "(%d %d %d)" % (n_square, n_square, n_z)
    nr = "(%d %d %d)" % (n_radial, n_square, n_z)
    blocks = [
        ((2, 3, 0, 1), nc, "centre"),
        ((3, 7, 4, 0), nr, "east"),
        ((0, 4, 5, 1), nr, "north"),
        ((1, 5, 6, 2), nr, "west"),
        ((2, 6, 7, 3), nr, "south"),
    ]
    out = [header_text]
    out.append("// Vertical pipe D = %s m, %s %s m, z up from the inlet at z = 0.\n"
               % (comment_number(2 * R), length_label, comment_number(length)))
    out.append("// O-grid: central square (half-side %s m) + four arc blocks; %d cells across,\n"
               % (comment_number(a), 2 * n_radial + n_square))
    out.append("// %d around, %d along z. Wall vertices on radius %s m (area-preserving %d-gon\n"
               % (n_theta, n_z, fmt(Rv), n_theta))
    out.append("// for R = %s m).\n\nscale 1;\n\nvertices\n(\n" % comment_number(R))
    for i, p in enumerate(pts):
        out.append("    (%s %s %s)  // %d\n" % (fmt(p[0]), fmt(p[1]), fmt(p[2]), i))
    out.append(");\n\nblocks\n(\n")
    for (v, n, name) in blocks:
        hexv = list(v) + [i + 8 for i in v]
        out.append("    hex (%s) %s simpleGrading (1 1 1)  // %s\n" % (" ".join(str(i) for i in hexv), n, name))
    out.append(");\n\nedges\n(\n")
    mids_outer = [(0.0, Rv), (-Rv, 0.0), (0.0, -Rv), (Rv, 0.0)]
    pairs = [(4, 5), (5, 6), (6, 7), (7, 4)]
    for layer, z in ((0, 0.0), (8, length)):
        for (i, j), (mx, my) in zip(pairs, mids_outer):
            out.append("    arc %d %d (%s %s %s)\n" % (i + layer, j + layer, fmt(mx), fmt(my), fmt(z)))
    if inner_bulge != 1.0:
        b = inner_bulge * a
        mids_inner = [(0.0, b), (-b, 0.0), (0.0, -b), (b, 0.0)]
        pairs_in = [(0, 1), (1, 2), (2, 3), (3, 0)]
        for layer, z in ((0, 0.0), (8, length)):
            for (i, j), (mx, my) in zip(pairs_in, mids_inner):
                out.append("    arc %d %d (%s %s %s)\n" % (i + layer, j + layer, fmt(mx), fmt(my), fmt(z)))
    out.append(");\n\n")

    def face(v, which):
        h = list(v) + [i + 8 for i in v]
        idx = {"zmin": (0, 3, 2, 1), "zmax": (4, 5, 6, 7), "x1max": (1, 2, 6, 5)}[which]
        return "(%s)" % " ".join(str(h[k]) for k in idx)

    out.append("boundary\n(\n")
    for name, typ, which, blks in (("inlet", "patch", "zmin", blocks), ("outlet", "patch", "zmax", blocks),
                                   ("wall", "wall", "x1max", blocks[1:])):
        out.append("    %s\n    {\n        type %s;\n        faces\n        (\n" % (name, typ))
        for (v, _, bname) in blks:
            out.append("            %s  // %s\n" % (face(v, which), bname))
        out.append("        );\n    }\n")
    out.append(");\n\nmergePatchPairs\n(\n);\n\n"
               "// ************************************************************************* //\n")
    return "".join(out)


def cell_count(n_square, n_radial, n_z):
    return (n_square * n_square + 4 * n_radial * n_square) * n_z
