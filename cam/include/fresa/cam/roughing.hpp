// Fresa — z-level roughing of stock − target with a flat cutter in one 3-axis setup.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The seed roughs every side region with a 3 mm two-flute flat cutter before finishing
// (seed A.4.1, Figs. A.20-A.21; it used Fusion 360). Fresa computes that pass itself, on
// height grids in the setup frame (tool axis +Z, millimetres) that the job assembly
// derives from the current stock and the target.
//
// Algorithm (per level z, levels from the highest stock top down by `stepdown` to the
// lowest finite floor, plus one level at each large flat floor plateau so flat faces are
// roughed to their exact height):
//  - A = {cells with floor <= z} (where the cutter centre may stand at z), M = {cells with
//    stockTop > z} (material at the level). The region to sweep is P = A ∩ {within R of
//    M}; its complement splits into T (not in A, or outside the grid: the target side)
//    and O (in A but farther than R from any material: air).
//  - Exact Euclidean distance transforms (Felzenszwalb-Huttenlocher, separable) give
//    dT, dO and d = min(dT, dO) over P. The passes are the iso-contours of d at
//    s0 + k * stepover * D (marching squares, s0 = 1.25 cells so that no contour vertex or
//    chord enters a forbidden cell), simplified by Douglas-Peucker (tolerance cell/4, a
//    chord is kept only if it stays in A and no nearer T than s0: deeper levels have a
//    larger T, so their passes stay within the band the levels above cut, and the shank
//    never meets the material those left beside T). When the stepover exceeds 0.45 D an extra
//    contour is added midway where a ridge of d would otherwise be left uncovered.
//  - Contours near air (most vertices closer to O than to T) are cut outside-in (from
//    the air towards the target, increasing d); contours near the target inside-out
//    (decreasing d): in a pocket that means from the centre to the walls, in an open
//    region from the far side to the target. The order follows the nesting tree of the
//    regions {d >= s_k}: air contours before a node's children, target contours after.
//  - Climb milling for a clockwise (M3) spindle: the material still uncut when a contour
//    is cut lies on the RIGHT of the direction of travel. Air contours keep the higher-d
//    side on the right, target contours the lower-d side: an island in an open slab is
//    circled clockwise seen from +Z, a pocket wall counter-clockwise.
//  - Entries, in order of preference: a stepover cut (<= D, at the level) from the
//    current position or from any point already visited at this level; a vertical
//    descent where the cutter footprint is already cleared or in air; a lead-in from an
//    air cell within D; a helix (diameter helixDiameter * D, descending at rampAngle) at
//    the point of the region farthest from the target, when it has room
//    (dT >= helix radius + 1 cell); a ramp descending along the contour itself at
//    rampAngle when the contour is at least 2 D long; otherwise the contour is skipped and
//    a warning says where. There is never a straight plunge into material. A contour that
//    could only be entered blind (helix, ramp) waits until the others of its level are cut
//    and is retried then (its neighbours usually give it a stepover start).
//  - Clean-up: cells of the level the contours missed (convex corners at large stepovers)
//    get a straight cut from the nearest visited point within D, to the cell centre or, for
//    a cell nearer T than s0, to the nearest point at least s0 from T within half a cell
//    (none in a strip one cell wide: it is left, counted in uncutArea).
//  - Links: a feed (MoveKind::Link) at the level when every cell within R (+1.5 cells) of
//    the segment is already cleared at this level and the centre stays in A; else a lift
//    to z + levelClearance when everything there is cleared by the levels above; else a
//    retract and rapids at clearanceZ. Rapids only happen at clearanceZ or where the
//    cutter footprint holds no material at the rapid's height.
//  - Every tool-centre position of every move satisfies floor(nearest cell) <= tool z.
//  - Flute length: a level is kept only while the highest material within R of A at that
//    level is at most fluteLength above it; the first level that would exceed it is raised
//    to that limit, the deeper ones are dropped, and a warning says so.
// Levels are planned in parallel (TBB) and linked serially in order: the result is the
// same bit for bit whatever the thread count.
//
// The grid should extend at least R plus a few cells beyond the stock so that open sides
// are entered from air; the grid border counts as forbidden for the cutter centre.
// A slot narrower than the cutter leaves its cells outside A: they are the target's side
// of the problem (reported by rest-material checks), not counted in uncutArea.
#pragma once

#include "fresa/cam/toolpath.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"

#include <limits>
#include <string>
#include <vector>

namespace fresa::cam {

/// A scalar field on a regular grid in the setup frame's XY plane. Values at cell centres
/// (x0 + i*cell, y0 + j*cell), i in [0, nx), j in [0, ny), row-major: z[j*nx + i]. mm.
/// A point belongs to the cell whose centre is nearest.
struct HeightGrid {
    double x0 = 0, y0 = 0;  ///< centre of cell (0, 0), mm
    double cell = 0.25;     ///< cell size, mm, > 0
    int nx = 0, ny = 0;     ///< cell counts, > 0
    std::vector<double> z;  ///< nx * ny values, mm (see each use for infinities)
};

struct RoughingInput {
    /// Top of the remaining material above each cell, mm; -infinity where the column holds
    /// no material (air, outside the stock). No NaN, no +infinity.
    HeightGrid stockTop;
    /// Lowest allowed tool-tip Z of the flat cutter centred at each cell, mm: drop-cutter on
    /// the target with a flat cutter of radius R + radial allowance, plus the axial
    /// allowance; -infinity where nothing is below, +infinity where the centre may never
    /// go. Same grid geometry as stockTop. No NaN.
    HeightGrid floor;
    double toolDiameter = 3.0;  ///< mm, the flat cutter (seed A.4.1: 3 mm); >= 4 cells
    double clearanceZ = 40.0;   ///< mm: safe plane above all material and all finite floors
    /// mm: no level deeper than this below the material it cuts. The tool's reach: the job
    /// passes the stick-out below the holder (z-level passes engage one stepdown of the
    /// flutes; what limits the depth is the holder).
    double fluteLength = 12.0;
};

struct RoughingParams {
    double stepdown = 1.0;        ///< mm per level, (0, fluteLength]
    double stepover = 0.4;        ///< fraction of the tool diameter, (0, 1]
    double rampAngleDeg = 3.0;    ///< helix/ramp descent angle, degrees, (0, 30]
    double helixDiameter = 0.9;   ///< helix diameter as a fraction of the tool diameter, (0, 2]
    double levelClearance = 1.0;  ///< mm above the level for short lifts and approaches, > 0
};

/// Flags: stepdown, rough-stepover, ramp-angle, helix-diameter, level-clearance.
const core::ParamTable<RoughingParams>& roughingParamTable();

struct RoughingResult {
    /// Tool-tip moves in the setup frame; starts with a rapid at clearanceZ and ends with a
    /// retract to clearanceZ. Empty when there is nothing to rough.
    Toolpath path;
    int levels = 0;         ///< Z levels that received at least one cut
    double cutLength = 0;   ///< mm, total length of the Cut moves
    std::vector<std::string> warnings;
    /// mm^2, summed over the levels: cells of material at a level whose own column the cutter
    /// could stand on (floor <= z) but that no pass of that level reached (skipped pockets,
    /// regions thinner than the contour offsets, levels dropped for the flute length).
    double uncutArea = 0;
};

/// Z-level roughing of the material above `input.floor`. Throws core::UsageError for
/// parameters out of range (including stepdown > fluteLength), core::InputError for
/// mismatched or malformed grids or a bad tool/clearance, core::Cancelled on cancel.
RoughingResult runRoughing(const RoughingInput& input, const RoughingParams& params, core::Progress& progress);

} // namespace fresa::cam
