// Fresa — continuous rotary finishing: a spiral that steps X while A turns (issue 4).
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The seed mills every side chart at a fixed A index (A.3.5). On the side zone of a part
// that the axis-perpendicular tool reaches, a rotary strategy (as Fusion 360's rotary
// finishing and Vectric's wrapping do) is faster and leaves no seams between the charts:
// the tool stays above the rotary axis, normal to it, and the part turns under it.
//
// Geometry. Work frame of a 4-axis setup (job.hpp): a stock point p_s is at Rx(A) p_s; the
// tool axis is +Z at work (x, 0). The tip height at (x, A) is the drop-cutter
// (drop_cutter.hpp) of the cutter along -Z at (x, 0) onto the mesh turned by A: the radius
// of the tip from the rotary axis. RadialDrop computes it for N angles per turn,
// A_j = j 360/N: per angle it gathers the triangles that can touch the tool's footprint
// (those within `reach` of the half-plane the tool stands over, found from each triangle's
// angular extent about X and its distance to the axis), turns them by A_j and indexes them
// along X alone (LineDropCutter, radial_index.hpp: every query of one angle lies on y = 0
// of the turned frame, so no 2-D grid is built; the answers are DropCutter's, bit for bit).
//
// Path. A spiral: sample k at A = k 360/N (degrees, cumulative: A keeps turning one way, no
// reversal, no backlash), X = x0 + (x1 - x0) k / (n N) over n turns, n from the stepover
// that leaves the scallop height (scallopStepover, for a flat surface along X). The samples
// at one angle index j come from one line index, so each index is built once. Runs of
// samples whose height is linear in k within `tolerance` are merged (X and A are linear in
// k, so the merged move is the same helix); the merged line may pass above a sample by
// the tolerance and below it by half the tolerance (a chord's sag on a convex surface). Between samples the tool moves on a straight
// line in (X, Z, A): where the heights bend down (a convex edge passes between two
// samples, the tip should rise between them), each such interval gets three more samples
// at quarter steps, which cuts the error of the straight line 16-fold (on a sharp edge
// from ~0.004 to ~0.0003 mm with a 1 mm ball).
//
// Safety. The tip is the highest of: the cutter on the target (`target`: the part with the
// material that must stay, in the stock frame), each wider tool part on the target (the
// shank from the flute length up), the shank above the flutes on the material present
// (`rest`: nothing deeper than the flutes is cut), and the holder kept above the highest
// material within its radius along X (a bound that holds at every angle), and `floor`.
#pragma once

#include "fresa/cam/drop_cutter.hpp"
#include "fresa/cam/radial_index.hpp"
#include "fresa/cam/toolpath.hpp"
#include "fresa/core/mesh.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace fresa::cam {

/// Per-angle drop-cutter indexes over the parts of a mesh near the tool's half-plane.
class RadialDrop {
public:
    /// `mesh` in the stock frame (axis +X, mm); `reach` (mm, > 0): the largest radius of the
    /// cutters that will be dropped (the tool footprint); `anglesPerTurn` >= 8. Throws
    /// core::InputError for an invalid mesh, core::UsageError for reach or angles out of range.
    RadialDrop(const core::Mesh& mesh, double reach, int anglesPerTurn);
    int anglesPerTurn() const noexcept { return n_; }
    /// The angle of index j, degrees in [0, 360).
    double angleDeg(int j) const;
    /// The triangles of the mesh that can meet a cutter of radius <= reach standing over
    /// (x, 0) at A_j, turned by A_j (work frame), as a drop-cutter index.
    DropCutter at(int j) const;
    /// The same for the angle (j + frac) 360 / N, 0 <= frac <= 1: the triangles of indices j
    /// and j + 1 (every triangle within reach at an angle between them is within reach at one
    /// of them when the angle step is at most 2 reach / radius, which the constructor's
    /// caller ensures: see runRotaryFinishing).
    DropCutter between(int j, double frac) const;
    /// The same triangles as at(j), as a line index (radial_index.hpp) for cutters of radius
    /// <= reach centred on y = 0: lineAt(j).drop(cutter, x, floor) ==
    /// at(j).drop(cutter, x, 0, floor) bit for bit, without building a 2-D grid. `xs` (mm,
    /// ascending, optional): the only X positions that will be queried (fewer triangles
    /// are turned and packed). The index refers to this RadialDrop's triangles: it must not
    /// outlive it; one index serves one thread.
    LineDropCutter lineAt(int j, std::span<const double> xs = {}) const;
    /// The same as between(j, frac), as a line index (see lineAt).
    LineDropCutter lineBetween(int j, double frac, std::span<const double> xs = {}) const;
    /// How many triangles at(j) holds.
    std::size_t triangleCount(int j) const;
    /// The reach given to the constructor (mm).
    double reach() const noexcept { return reach_; }

private:
    DropCutter build(const std::vector<std::uint32_t>& members, double angleRad) const;
    std::span<const std::uint32_t> membersOf(int j) const;
    std::vector<std::uint32_t> membersBetween(int j) const;
    std::vector<TriangleCorners> corners_;  ///< the mesh's fan triangles, stock frame
    std::vector<std::size_t> start_;        ///< CSR over angle indices
    std::vector<std::uint32_t> members_;    ///< triangle indices per angle index
    double reach_ = 0;
    int n_ = 0;
};

struct RotaryParams {
    double scallop = 0.02;        ///< mm: sets the X advance per turn (0.02 as the raster's)
    double sampleStep = 0.2;      ///< mm: arc between samples at the largest radius, (0, 5]
    double tolerance = 0.002;     ///< mm: merge samples whose height is linear within this, [0, 0.1]
};

/// Flags: rotary-scallop, rotary-sample-step, rotary-tolerance.
const core::ParamTable<RotaryParams>& rotaryParamTable();

struct RotaryInput {
    const core::Mesh* target = nullptr;  ///< stock frame: the part and what must stay (required)
    const core::Mesh* rest = nullptr;    ///< stock frame: the material before the pass (optional)
    Cutter cutter;                       ///< ball or bull
    /// Wider parts above the cutter, each a flat disc `offset` mm above the tip, kept off
    /// the target (the shank from the flute length up).
    struct Part {
        Cutter cutter;
        double offset = 0;
    };
    std::vector<Part> above;
    double fluteLength = 3;     ///< mm: the shank disc (diameter shankDiameter) stays above `rest` by this
    double shankDiameter = 1;   ///< mm, >= cutter diameter
    double holderDiameter = 19; ///< mm
    double stickout = 20;       ///< mm from the tip to the holder's bottom
    double x0 = 0, x1 = 0;      ///< mm: the tool axis sweeps X over [x0, x1], x0 < x1
    double outerRadius = 36;    ///< mm: the largest radius of the material (sample spacing, holder bound)
    double clearanceZ = 41;     ///< mm: work Z above all material, where the pass starts and ends
    double floor = 0.5;         ///< mm: lowest tip radius
};

struct RotaryResult {
    /// Work frame, A in ToolpathMove::a (cumulative degrees): a rapid to the clearance at
    /// A = 0 above x0, a ramp down, the spiral's cuts, a rapid back to the clearance.
    Toolpath path;
    double stepover = 0;       ///< mm of X per turn
    int anglesPerTurn = 0;
    int turns = 0;
    std::size_t samples = 0;   ///< tip heights computed
    /// The tip radius of every sample k (A = 360 k / anglesPerTurn, X = x0 + (x1 - x0) k /
    /// (samples - 1)), mm, before merging.
    std::vector<double> tips;
    double minTip = 0, maxTip = 0;  ///< mm: the lowest and highest tip radius on the spiral
    std::vector<std::string> warnings;
};

/// Plans the spiral. Throws core::UsageError for parameters out of range or an empty X
/// range, core::InputError for invalid meshes; core::Cancelled on cancel.
RotaryResult runRotaryFinishing(const RotaryInput& input, const RotaryParams& params, core::Progress& progress);

} // namespace fresa::cam
