// Fresa — the fabrication sequence (seed A.3.5): per-setup stock and target meshes by exact booleans.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// For a finished plan (as a JobPlan, job.hpp) this step
//  1. embeds every side setup's charts in the stock (seed A.3.5 "Embedding chart surfaces
//     into the stock", Figs. A.10, A.11): a height field seen from the setup's direction,
//     the chart surface itself, walls tilted by the wall angle (25 deg from the milling
//     direction) for `firstLayerOffset` mm beyond the chart boundary, then steps
//     orthogonal to the direction (treads `stepWidth` wide, risers `stepHeight` high) out
//     to the stock surface. shape_k is the closed solid below that height field;
//  2. orders the side setups by the conflict matrix of eq. A.7 with the greedy rule of
//     eq. A.9 (ties: the largest sum of M(d, c), the area that stops conflicting);
//  3. chains exact CGAL corefinement booleans (Epeck kernel, exact points kept between the
//     operations): stock_1 = the stock cylinder, target_k = stock_k ∩ shape_k,
//     stock_{k+1} = target_k; then the two end setups (3-axis, after unclamping) the same
//     way, with the material around each end removed down to the model's mid length so
//     the scrap comes off easily (seed A.3.5, last paragraph). The mold of the first end
//     is not built here (job.cpp makes the mold program).
//
// Height field of setup k (grid nodes `resolution` mm apart, setup frame), per column p:
//   M(p)  the top of the model in the column (-inf: the column misses the model, "air");
//   the column is *done* when that top face belongs to a chart milled in setup k or before,
//   *later* when it belongs to a later side chart or to an end region, *air* otherwise.
//   Free columns seed the walls: done columns at M(p); with clearAir, air columns farther
//   than `protectMargin` mm from every later column at z = -resolution/4, a quarter cell
//   below the rotation-axis plane (a side setup does not cut deeper: that is the opposite
//   side's material). The quarter cell makes the clearings of different setups overlap
//   where the axis runs through air (holes, gaps): with every floor through the axis, the
//   material left there shrank to the axis line or to a sheet of no thickness, and the
//   exact intersection was not a 2-manifold (issue 3: kitten, 3holes). The end setups
//   likewise clear to a quarter cell past the model's mid length.
//   H(p) = max(M(p), keep(p), min over free q of base(q) + g(|p - q|)),
//   g(r) = r cot(wallAngle) for r <= firstLayerOffset, then
//          firstLayerOffset cot(wallAngle) + stepHeight ceil((r - firstLayerOffset) / stepWidth).
//   keep(p): the stock beyond the model's ends (chuck and tail-stock) and the top/bottom
//   regions extruded along the axis to the stock's end faces stay while the sides are
//   milled (seed Fig. A.3a). Since H >= M, no setup cuts the model (beyond the grid
//   approximation); the conflicts of eq. A.7 are the later charts' faces that a setup's
//   removal touches. Letting done columns (not only the current chart) seed the walls
//   removes the fins the seed's walls leave between adjacent charts.
//   The mesh's top vertices take max(H, M of the 8 neighbour nodes): a conservative
//   (outward) approximation, so the targets contain the model dilated by up to one cell.
//   Horizontal runs of cells (floors, treads, kept slabs) are merged into strips, so the
//   shapes carry few triangles outside the model's top (the same solid). The conflicts
//   (eq. A.7) ignore reaches shallower than the quarter cell.
//   The rounding of each exact stock/target to float (and its repair) runs in TBB tasks
//   beside the next boolean; the results do not depend on the thread count.
//
// Frames (all mm):
//  - stock frame (job.hpp): rotation axis +X, Y = Z = 0 on it, stock x in [0, L];
//    p_s = R (p - stockCentre) + (L/2, 0, 0), rows of R: a, u, a x u
//    (u = referencePerpendicular(a), visibility.hpp).
//  - side setup frame: p = Rx(A) p_s (right-handed about +X), A in [0, 360) chosen so the
//    setup's chart faces look at +Z (the tool comes down along -Z: the milling direction
//    "travel" maps to -Z); the model stays on the rotation axis (Y = Z = 0), x in [0, L].
//    Same as the work coordinates of job.hpp.
//  - end setup frame (as job.cpp): the end looks at +Z, X = Y = 0 on the stock's axis,
//    Z = 0 on the stock's end face: bottom end (x = 0) p = (y_s, -z_s, -x_s),
//    top end (x = L) p = (y_s, z_s, x_s - L).
#pragma once

#include "fresa/cam/job.hpp"
#include "fresa/core/mesh.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"

#include <Eigen/Core>

#include <filesystem>
#include <string>
#include <vector>

namespace fresa::cam {

struct FabricationParams {
    double wallAngle = 25.0;         ///< degrees between the tilted walls and the milling direction (seed A.3.5)
    double firstLayerOffset = 3.0;   ///< mm: horizontal width of the tilted band (seed code: 3)
    double stepWidth = 5.0;          ///< mm: tread of each step beyond the band (seed code: 5)
    double stepHeight = 15.0;        ///< mm: riser of each step (seed code: 15)
    double resolution = 0.5;         ///< mm: height-field grid spacing (the targets' tolerance)
    double protectMargin = 3.0;      ///< mm: air this close to a later chart's column is not cleared
    bool clearAir = true;            ///< clear the air beside the model down to the axis plane (false: the seed's walls only)
    int stockSegments = 128;         ///< polygon sides of the stock cylinder (chord error R (1 - cos(pi/n)))
    /// Fraction of a cell, [0, 1]: the k-th side setup of the chain (k = 1, 2, ...) samples
    /// its height field on the grid shifted along the axis by -gridStagger frac(k phi) cells
    /// (phi the golden ratio; the conflict matrix keeps the unshifted grid). With one grid
    /// for all setups (0), every side shape has its creases on the same planes x = const,
    /// and each boolean meets the earlier shapes' faces edge on edge in those planes:
    /// degenerate cases that CGAL's exact kernel decides in rational arithmetic. 1 spreads
    /// the setups' grids over the whole cell (by the three-gap theorem the golden-ratio
    /// offsets stay evenly spread for any number of setups: no two grids nearly coincide,
    /// which would bring back near-degenerate slivers); each shape still contains the model
    /// dilated by up to one cell of its own grid. Measured on david (9 sides + 2 ends): the
    /// fabrication from about 128 s (0, loaded machine) to 53 s CPU (1). The rounded meshes stay within
    /// 2e-7 of the exact volumes (the repair flips the slivers' caps instead of collapsing
    /// them), and the area milled from a non-planned direction moves within the spread that
    /// the grid's phase alone gives with one grid (david, 10 phases: 321 to 847 mm^2, mean
    /// 413 with 0, 426 with 1; kitten: mean 547 and 558).
    double gridStagger = 1.0;
    bool endSetups = true;           ///< add the two end setups after the sides
    bool bottomFirst = true;         ///< mill the bottom end (x = 0) first, as JobParams::bottomFirst
};

/// Flags: wall-angle (deg), first-layer-offset, step-width, step-height, fab-resolution,
/// protect-margin (mm), clear-air, stock-segments, fab-grid-stagger (cells), fab-end-setups,
/// fab-bottom-first.
const core::ParamTable<FabricationParams>& fabricationParamTable();

struct FabricationSetup {
    enum class Kind { Side, EndFirst, EndSecond } kind = Kind::Side;
    std::string name;                  ///< "side-a090", "end-bottom", "end-top" (job.cpp's names)
    double aDeg = 0;                   ///< side setups: A index in degrees, [0, 360); ends: 0
    std::vector<int> charts;           ///< chart ids (JobPlan::ChartInfo::id) finished here
    /// Stock frame -> setup frame: p = rotation p_s + offset.
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    core::Vec3 offset = core::Vec3::Zero();
    core::Mesh stock;                  ///< setup frame, closed, triangles
    core::Mesh target;                 ///< setup frame, closed, triangles: stock ∩ shape
    core::Mesh shape;                  ///< setup frame: the embedded shape (closed height-field solid)
    double stockVolume = 0, targetVolume = 0;  ///< mm^3
    double removedVolume = 0;          ///< mm^3: stockVolume - targetVolume
    /// mm^2 of faces of later setups' charts that this setup's removal touches (eq. A.7 on
    /// the final shapes: milled from a non-planned direction).
    double conflictArea = 0;
};

struct Fabrication {
    std::vector<FabricationSetup> setups;      ///< milling order: sides, then the ends
    /// Conflict matrix of eq. A.7 between the side setups, in milling order: conflict[i][j]
    /// = mm^2 of setup j's chart faces reached by setup i's independent embedding.
    std::vector<std::vector<double>> conflict;
    double orderCost = 0;              ///< mm^2: eq. A.8 of the chosen order
    double wrongDirectionArea = 0;     ///< mm^2: sum of FabricationSetup::conflictArea
    /// With the end setups: the mold the part stands in, first end down, while its second
    /// end is milled (seed A.3.5). Closed, triangles; mold frame, mm: X and Y of the second
    /// end's setup frame (X = Y = 0 on the stock's axis), Z = 0 on the block's top face; the
    /// pocket is the exact negative of the model's lower side, moldDepth deep (job.cpp mills
    /// the same pocket with a seat clearance). Empty without end setups.
    core::Mesh mold;
    double moldDepth = 0;              ///< mm
    std::vector<std::string> warnings;
};

/// Builds the sequence. Preconditions: plan.model closed and manifold (the plan's prepared
/// model), plan.faceChart one entry per face indexing plan.charts, at least one side chart,
/// every side chart's travel orthogonal to plan.axis. Throws core::UsageError for
/// parameters out of range, core::InputError for a plan that does not fit the rules above
/// or its stock (naming what), core::Cancelled on cancel. Stages: "fabrication order",
/// "fabrication side", "fabrication ends". Deterministic.
Fabrication runFabrication(const JobPlan& plan, const FabricationParams& params, core::Progress& progress);

/// What plan.json records per setup: relative paths (forward slashes) and the frame.
struct FabricationFileEntry {
    std::string name;                  ///< setup name
    std::string directory;             ///< "setups/01-side-a090"
    std::string stock, target;         ///< "setups/01-side-a090/stock.stl", ".../target.stl"
};
struct FabricationFiles {
    std::vector<FabricationFileEntry> setups;  ///< same order as Fabrication::setups
    std::string mold;                  ///< "mold.stl", or empty without a mold
    std::string frame;                 ///< one sentence: the setup frames (for plan.json)
};

/// Writes DIR/setups/NN-<name>/stock.stl and target.stl (binary STL, atomic, NN from 01
/// in milling order) and DIR/mold.stl when there is a mold, creating the folders. Throws
/// core::OutputError on failure.
FabricationFiles writeFabrication(const Fabrication& fabrication, const std::filesystem::path& dir);

/// JSON text of an array, one object per setup in milling order: name, kind, a_deg,
/// charts, stock, target (relative paths), volumes (mm^3), conflict area (mm^2), and the
/// setup's rotation/offset from the stock frame. Deterministic (C locale, shortest form).
std::string fabricationSetupsJson(const Fabrication& fabrication, const FabricationFiles& files);

namespace detail {
/// The erosion that builds the embedding's walls, exposed for tests: `values` is a grid of
/// nx x ny nodes (row-major, node (i, j) at j * nx + i) spaced `cell` mm; the result holds
/// per node the minimum of the values at the nodes within `radius` mm (distance <= radius +
/// 1e-9 mm, the node itself included), nodes off the grid and +inf values ignored (+inf
/// where none is left). Preconditions: values.size() == nx * ny, cell > 0, radius >= 0.
/// diskMinimum takes the disk row by row with sliding-window minima (O(radius / cell) per
/// node); diskMinimumDirect tries every node of the disk. Both give the same values.
std::vector<double> diskMinimum(const std::vector<double>& values, int nx, int ny, double cell, double radius);
std::vector<double> diskMinimumDirect(const std::vector<double>& values, int nx, int ny, double cell, double radius);
} // namespace detail

} // namespace fresa::cam
