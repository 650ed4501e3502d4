// Fresa — the 4-axis fabrication plan (seed appendix A), step by step.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// runPlan() chains the planning steps on one model:
//   prepare (A.3.1: scale to the model height, centre, Taubin prefilter)
//   -> saliency (A.3.3, Lee et al.)           phase S of Table A.1
//   -> best rotation axis (A.3.2, eqs. A.2/A.3) phase O
//   -> per-face visibility (A.3.2, eq. A.4)   \ phase A
//   -> segmentation into charts (A.3.3, eqs. A.4/A.5, graph cut, small-chart merge) /
//   -> boundary smoothing (A.3.3, Fig. A.8; boundary_smoothing.hpp): the chart boundaries are
//      smoothed and the faces split along them. The same refinement is applied to the
//      unfiltered and the filtered model, and every per-face result (visibility rows,
//      saliency, top/bottom faces, charts) is carried to the new faces through their parent
//      face, so everything after this point (detail recovery, segmentation.ply, jobs) sees a
//      finer mesh with smoother charts. Plan::boundary keeps the refinement (parent faces).
//   -> detail recovery (A.3.4, eq. A.6) of the filtered model under the charts' constraints
// The fabrication sequence (A.3.5) runs after the plan (fabrication.hpp). plan.json records
// which steps ran.
//
// Frames: the prepared model is in millimetres, centred on its bounding box. The rotation
// axis is a unit direction in that frame. A setup's frame (for the stock/target meshes of
// later steps) has its milling direction along -Z (the chart looks at +Z) and the rotation
// axis along machine X through the stock's centre.
#pragma once

#include "fresa/cam/axis.hpp"
#include "fresa/cam/boundary_smoothing.hpp"
#include "fresa/cam/detail_recovery.hpp"
#include "fresa/cam/prepare.hpp"
#include "fresa/cam/saliency.hpp"
#include "fresa/cam/segment.hpp"
#include "fresa/cam/stock.hpp"
#include "fresa/cam/visibility.hpp"
#include "fresa/core/mesh.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace fresa::cam {

struct PlanParams {
    PrepareParams prepare;
    AxisParams axis;                 ///< `fits` is set by runPlan from the stock
    VisibilityParams visibility;
    SaliencyParams saliency;
    SegmentParams segment;
    BoundarySmoothingParams boundary;
    DetailRecoveryParams recovery;
    std::optional<core::Vec3> userAxis;          ///< overrides the axis search
    std::filesystem::path saliencyFile;          ///< per-face saliency overriding the automatic one
};

/// Every declared parameter of every step, as name -> value text (for plan.json and the
/// CLI). Names are unique across the steps.
std::map<std::string, std::string> planParameterValues(const PlanParams& params);
/// Sets one parameter by its flag name, whichever step declares it; returns false when no
/// step has it. Throws core::UsageError for a bad value.
bool setPlanParameter(PlanParams& params, const std::string& name, const std::string& value);
/// The declarations of all steps, in pipeline order (for help texts and GUI panels).
std::vector<core::ParamInfo> planParameterInfos();

/// Seconds per phase, named as the columns of seed Table A.1.
struct PlanTimings {
    double prepare = 0;       ///< scale, check, Taubin (not in Table A.1)
    double saliency = 0;      ///< S
    double orientation = 0;   ///< O: the axis search
    double association = 0;   ///< A: visibility + segmentation
    double boundarySmoothing = 0;  ///< boundary smoothing and mesh refinement (A.3.3, Fig. A.8)
    double recovery = 0;      ///< detail recovery (A.3.4; the seed counts it in its phase M)
    double total = 0;
};

struct Plan {
    PrepareResult prepared;
    StockFit fit;                    ///< the stock fit along the chosen axis
    AxisResult axis;
    Visibility visibility;
    SaliencyResult saliency;
    Segmentation segmentation;
    /// Boundary smoothing (A.3.3, Fig. A.8): its refinement maps the faces and vertices of
    /// `prepared` (and of everything per face here) to those of the mesh the segmentation
    /// saw; an empty refinement when it did not run. lengthBefore/After are on the filtered model.
    BoundarySmoothingResult boundary;
    /// Detail recovery (A.3.4) of the filtered model under the charts' height-field
    /// constraints; empty `restored` when it did not run (turned off, or no prefilter).
    DetailRecoveryResult recovery;
    std::vector<std::uint32_t> neverVisibleFaces;  ///< faces visible along no direction
    double neverVisibleArea = 0;     ///< mm^2
    double sideArea = 0, topArea = 0, bottomArea = 0;  ///< mm^2
    PlanTimings timings;
    std::vector<std::string> warnings;
};

/// Runs the steps above. Throws core::InputError for a model that cannot be planned (does
/// not fit the stock along any axis, non-manifold, ...), core::Cancelled on cancel.
Plan runPlan(const core::Mesh& input, const PlanParams& params, core::Progress& progress);

/// Facts about the input file that the plan records.
struct PlanSource {
    std::string file;        ///< as the user named it
    std::string sha256;      ///< of the file's bytes
};

/// plan.json text: deterministic (no timings; see planTimingsJson) and stable key order.
std::string planJson(const Plan& plan, const PlanParams& params, const PlanSource& source);
std::string planTimingsJson(const Plan& plan);

/// The prepared model (unfiltered detail) with per-face chart labels (Segmentation::faceChart),
/// a distinct colour per chart, and the per-face saliency as the scalar.
core::Mesh segmentationMesh(const Plan& plan);

/// Colour of chart `id`: well-separated hues (golden-angle steps), deterministic.
core::Rgba chartColor(int id);

/// Writes plan.json, timings.json and segmentation.ply into `dir` (created if needed),
/// each atomically.
void writePlan(const Plan& plan, const PlanParams& params, const PlanSource& source,
               const std::filesystem::path& dir);

} // namespace fresa::cam
