// Fresa — finishing of one chart in its setup frame: a parallel raster by drop-cutter.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Issue 4, "Finishing": a parallel raster by drop-cutter on the target, with a ball or bull
// cutter; the stepover comes from a scallop height; the raster angle is chosen per chart;
// the raster stops at the chart's embedding walls.
//
// The target is the whole model in the setup frame (DropCutter), so no pass can gouge any
// part of it, whichever chart the pass belongs to. The chart is a mask on a grid in the
// setup's XY plane: the chart's faces projected along Z, dilated by an overlap so the
// seams between neighbouring charts are milled from both sides (seed A.3.5, Fig. A.10b:
// the embedding's tilted walls exist to reach the chart's border). A raster sample whose
// cutter centre falls outside the mask is not cut: the raster stops at the mask's border,
// which is where the chart's embedding walls stand.
//
// Raster angle: along the principal direction of the chart's footprint (the largest
// eigenvector of the area-weighted covariance of the projected faces), so the passes are
// as long and few as possible; rounded to whole degrees so that a 1e-12 change of the
// input cannot turn the raster. The user may give the angle instead.
//
// Between two samples the cutter moves in a straight line, which would cut the corner of a
// convex edge between them: a segment whose midpoint's drop-cutter height is above the
// chord by more than 1e-4 mm is split there, recursively (down to sampleStep / 256). The tool's
// height has cliffs where a shank or holder starts to clear something, and a chord from the
// top of one may leave it anywhere: a chord steeper than 45 deg whose midpoint height is
// far from the mean of its ends is bisected towards the jump and split where it passes
// below the tool's height. Merged chords never pass below a sample.
//
// Passes run zig-zag (every other line reversed): a ball cutter leaves the same surface
// climbing or conventional, and zig-zag halves the links. Consecutive passes on adjacent
// lines are joined by a cut along the target (the step between them is one stepover);
// other links lift to a local safe height over the current stock (stockTop, the material
// before this operation, dilated by the cutter radius) and feed across (MoveKind::Link),
// or go up to the clearance when they are longer than maxLinkDistance.
#pragma once

#include "fresa/cam/drop_cutter.hpp"
#include "fresa/cam/roughing.hpp"
#include "fresa/cam/toolpath.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"

#include <cstdint>
#include <limits>
#include <vector>

namespace fresa::cam {

/// Cells of a grid in the setup's XY plane: cell (i, j) covers the square centred at
/// (x0 + i cell, y0 + j cell); row-major [j nx + i].
struct GridMask {
    double x0 = 0, y0 = 0, cell = 0.25;
    int nx = 0, ny = 0;
    std::vector<std::uint8_t> on;
    /// Optional (empty or nx ny values): the lowest height of the chart's surface at or
    /// around each cell, mm. A finishing sample whose cutter tip falls more than
    /// FinishingInput::wallDepth below it has left the chart (over an edge, down a wall):
    /// the raster stops there.
    std::vector<float> low;

    /// Whether the cell containing (x, y) is on; false outside the grid.
    bool at(double x, double y) const;
    /// Index of the cell containing (x, y), or -1 outside the grid.
    long long cellOf(double x, double y) const;
    std::size_t count() const;
};

struct FinishingParams {
    double scallop = 0.02;       ///< mm, scallop height that sets the stepover (issue 4: 0.02)
    double sampleStep = 0.1;     ///< mm between drop-cutter samples along a pass, (0, 5]
    double tolerance = 0.002;    ///< mm, chord tolerance when collinear samples are merged, [0, 0.1]
    double linkClearance = 1.0;  ///< mm above the local stock for links, (0, 50]
    double maxLinkDistance = 20; ///< mm: longer links go up to the clearance, (0, 1000]
    /// Raster angle in degrees from the setup's X axis, [-1, 360); -1: automatic (above).
    double rasterAngleDeg = -1;
};

/// Flags: scallop, finish-sample-step, finish-tolerance, link-clearance, max-link, raster-angle.
const core::ParamTable<FinishingParams>& finishingParamTable();

struct FinishingInput {
    const DropCutter* target = nullptr;  ///< the model in the setup frame
    Cutter cutter;                       ///< ball or bull (a flat is accepted)
    /// The parts of the tool above the cutter that are wider than it (the shank from the
    /// flute length up, the holder from the stick-out up), each a flat cutter starting
    /// `offset` mm above the tip: the passes keep them off the target too (issue 4, "holder
    /// clearance"), the tip height being the max of drop(cutter) and drop(part) - offset.
    /// Give them their diameter plus the roughing allowance so they also clear the stock
    /// that roughing left. Empty: the cutter alone.
    struct ToolPart {
        Cutter cutter;
        double offset = 0;  ///< mm above the tip, >= 0
    };
    std::vector<ToolPart> above;
    GridMask region;                     ///< where the cutter centre may cut
    /// Material before this operation, top per cell, -infinity for air; may be empty
    /// (nx = 0): links then go to the clearance.
    HeightGrid stockTop;
    /// Optional (nx = 0: none): the lowest tip height allowed at each cell, mm (the shank and
    /// holder kept off the material that is really there; see toolClearanceFloor).
    HeightGrid minTip;
    /// Top-down bands (issue #5, shank and holder clearance): when `clearanceParts` is not
    /// empty and `clearanceStock` is given, the tool's wider parts are kept off the material
    /// as it is when they get there, not as it was before the operation. A short-fluted
    /// cutter cannot follow a steep wall in one raster: its shank, a few mm above the tip,
    /// meets the roughing allowance and the roughing's steps that the passes further along
    /// have not cut yet, and a floor against `clearanceStock` alone would stop the tip high
    /// on every wall steeper than about 50 deg (fresa verify on the kitten: 1,600 mm^2 left
    /// 0.1-1 mm proud). So the raster runs in bands, from the top down, each
    /// `depth = min part height - max(0.5, 2 cells)` mm deep: in band k the tip goes no
    /// lower than zHigh - k depth, and no lower than toolClearanceFloor(stock_k, parts);
    /// stock_1 = clearanceStock, and after each band stock_{k+1} = min(stock_k, the lower
    /// envelope of the cutter over the band's samples) (the tip at a sample plus the cutter's
    /// profile at the cell's distance: an upper bound of what is left). Within the bands'
    /// footprint the material above the tip's band is then the target itself, which the
    /// `above` parts already clear exactly: the floor leaves out the cells whose material
    /// bound is within `finishedTolerance` of the target's top there, and the caller gives
    /// `above` at least that margin. A band cuts only the samples
    /// where its tip is lower than the previous band's and the cutter meets material there:
    /// nothing is milled twice, and the air the roughing cleared is not raster-cut band by
    /// band.
    HeightGrid clearanceStock;
    /// The wider parts for the bands: (diameter, height of its bottom above the tip), mm.
    std::vector<std::pair<double, double>> clearanceParts;
    /// mm, >= 0: material within this of the target counts as finished (see above). The
    /// parts' margin is sideways, so on a wall of slope s (the smaller one-sided difference
    /// of the target's top per axis, between 1 and 3) the height allowed is s times this.
    double finishedTolerance = 0.05;
    double floorZ = -1e9;                ///< mm: no cut below this (e.g. the stock's bottom)
    double wallDepth = 0.5;              ///< mm below GridMask::low a pass may still go
    double clearanceZ = 40;              ///< mm: safe plane above all material
    /// Area-weighted covariance of the chart's projected faces (xx, xy, yy) for the
    /// automatic raster angle; all zero: X direction.
    double covXX = 0, covXY = 0, covYY = 0;
};

struct FinishingResult {
    Toolpath path;
    double stepover = 0;        ///< mm, from the scallop
    double rasterAngleDeg = 0;  ///< the angle used
    int passes = 0;             ///< cut segments
    std::size_t samples = 0;    ///< drop-cutter evaluations
    double cutLength = 0;       ///< mm
    int bands = 1;              ///< top-down bands run (FinishingInput::clearanceParts)
};

/// The raster of one chart. The path starts with a Rapid at clearanceZ above the first
/// pass and ends with a Rapid back up to clearanceZ. Throws core::InputError without a
/// target, core::UsageError for parameters out of range, core::Cancelled on cancel.
FinishingResult runFinishing(const FinishingInput& input, const FinishingParams& params,
                             core::Progress& progress);

/// Maximum of `g` over the cells whose centres lie within `radius` (mm) of each cell's
/// centre (a disc). Rows are filtered by van Herk / Gil-Werman sliding maxima, one pass per
/// distinct half-width, then combined: O(n r).
HeightGrid maxFilter(const HeightGrid& g, double radius);
/// The same, minimum.
HeightGrid minFilter(const HeightGrid& g, double radius);

/// Lowest tip heights that keep a tool's wider parts off the material `top` (mm, per cell,
/// -infinity for air): for each part (diameter, height of its bottom above the tip), the
/// highest material under its footprint minus that height. -infinity where nothing limits.
HeightGrid toolClearanceFloor(const HeightGrid& top, const std::vector<std::pair<double, double>>& parts);

/// The tip height of the tool (cutter and optional shank, as in FinishingInput) at (x, y).
double dropTool(const FinishingInput& input, double x, double y);

/// Raster angle (degrees in [0, 180), whole degrees) along the principal direction of a
/// 2x2 covariance; 0 for an isotropic or empty one.
double principalRasterAngle(double covXX, double covXY, double covYY);

} // namespace fresa::cam
