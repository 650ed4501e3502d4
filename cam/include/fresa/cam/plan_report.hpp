// Fresa — the plan's report.html: the saliency, the segmentation from several views and each setup's stock and target, as offscreen PNG pictures.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// What `fresa plan -o DIR` writes beside plan.json (issue #3, "DIR/report.html with PNG
// pictures rendered offscreen"), so that an operator can check a plan in a browser before
// making its toolpaths:
//   saliency.png      the per-vertex saliency of seed A.3.3 (Lee et al., normalised), heat
//                     colours, four views round the rotation axis;
//   segmentation.png  the charts in their chart colours (cam::chartColor, as segmentation.ply),
//                     four views round the axis and the two ends;
//   setup-NN.png      per setup of the fabrication sequence (seed A.3.5, when planned): its
//                     stock and its target in the setup frame, seen along the milling
//                     direction and obliquely.
// The pictures come from cam::renderMesh (an orthographic z-buffer, no GPU, no display), so
// the report is the same bytes for the same plan. Views round the axis: the axis points up
// in each picture, the views look from four directions 90 degrees apart starting at the
// direction of the side chart with A = 0 (Visibility::directions), so the first picture
// shows what setup A = 0 mills.
#pragma once

#include "fresa/cam/plan.hpp"
#include "fresa/core/mesh.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace fresa::cam {

/// One setup of the fabrication sequence, for its picture and its table row.
struct PlanReportSetup {
    std::string name;           ///< "side-a090", "end-bottom", ...
    double aDeg = 0;            ///< side setups: A, degrees
    std::vector<int> charts;    ///< chart ids finished here
    core::Mesh stock, target;   ///< setup frame (milling direction along -Z: the tool comes from +Z), mm
    double stockVolume = 0, targetVolume = 0;  ///< mm^3
    std::string stockFile, targetFile;         ///< relative to the plan folder ("" none)
};

struct PlanReportOptions {
    int imageSize = 320;  ///< px, side of each view, in [16, 4096]
};

/// Writes DIR/report.html, saliency.png, segmentation.png and setup-NN.png (1-based, one per
/// entry of `setups`), each atomically. `source` names the model. Throws core::OutputError;
/// core::UsageError for an image size out of range.
void writePlanReport(const Plan& plan, const PlanParams& params, const PlanSource& source,
                     const std::vector<PlanReportSetup>& setups, const std::filesystem::path& dir,
                     const PlanReportOptions& options = {});

} // namespace fresa::cam
