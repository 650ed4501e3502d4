// Fresa — a whole 4-axis job from a plan: setups, toolpaths and G-code programs (issue 4).
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Frames (ARCHITECTURE.md "Coordinate conventions"):
//  - stock frame: the rotation axis is +X, Y = Z = 0 on it, the stock spans x in [0, L].
//    The plan's model (mm, centred on its bounding box) maps to it by
//      p_s = R (p - c) + (L/2, 0, 0),   rows of R: a, u, a x u,
//    a the plan's axis, u = referencePerpendicular(a) (visibility.hpp), c the stock fit's
//    centre (StockFit::centre). A side direction at angle t (visibility.hpp) becomes
//    (0, cos t, sin t) in the stock frame.
//  - work coordinates of a side setup (G54 of its program): X = 0 at the stock's left
//    face, Y = Z = 0 on the rotary axis, tool along -Z; a stock point p_s is at Rx(A) p_s
//    (right-handed about +X). Setup k turns A so that its chart's elevation (-travel) is +Z.
//  - an end setup (3-axis, after unclamping; seed A.3.5, Fig. A.3b): the end looks +Z,
//    X Y = 0 on the stock's axis, Z = 0 on the stock's end face.
//
// Setups (seed A.3.5): the side charts grouped by milling direction, one A index each,
// ordered greedily by the conflict matrix of eqs. A.7-A.9; then the two ends. While the
// sides are milled, the top and bottom regions stay attached to the clamped stock ends
// (seed Fig. A.3a): their faces extruded along the axis to the stock's end faces are kept
// out of every side setup's reach.
//
// Between the ends, a mold: a pocket in a block that holds the part by its first end while
// the second is milled (seed A.3.5, Fig. A.22).
//
// Each setup: roughing (z-level clearing of the material left by the previous setups,
// roughing.hpp) with the flat cutter, then finishing (raster per chart, finishing.hpp)
// with the ball or bull cutter. The material left by the previous setups is the tri-dexel
// simulation (dexel_stock.hpp) of their roughing programs, so every roughing is
// rest-aware.
#pragma once

#include "fresa/cam/finishing.hpp"
#include "fresa/cam/plan.hpp"
#include "fresa/cam/rotary.hpp"
#include "fresa/cam/roughing.hpp"
#include "fresa/cam/toolpath.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"
#include "fresa/gcode/post.hpp"
#include "fresa/gcode/program_builder.hpp"
#include "fresa/machine/profile.hpp"
#include "fresa/machine/tool_library.hpp"

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace fresa::cam {

/// What a job needs from a plan (from a Plan in memory, or read back from a plan folder).
struct JobPlan {
    core::Mesh model;                ///< the prepared model, mm, triangles
    std::vector<int> faceChart;      ///< per face: index into charts
    struct ChartInfo {
        int id = 0;
        enum class Kind { Top, Bottom, Side } kind = Kind::Side;
        core::Vec3 travel = core::Vec3::Zero();  ///< unit milling direction, model frame
        double area = 0;                          ///< mm^2
    };
    std::vector<ChartInfo> charts;
    core::Vec3 axis = core::Vec3::UnitZ();   ///< unit rotation axis, model frame
    core::Vec3 stockCentre = core::Vec3::Zero();  ///< StockFit::centre, model frame, mm
    Stock stock;
    std::string source;                      ///< model file as named in the plan
    std::string sourceSha256;                ///< of the model file
    std::string planSha256;                  ///< of plan.json, when read from a folder
    std::vector<std::string> unreachable;    ///< the plan's warnings about faces no cutter reaches
    /// Where the plan folder is, relative to the job folder when possible (job.json's
    /// "plan_dir"; `fresa verify` reads the model from it). Empty: unknown.
    std::string planDir;
};

JobPlan jobPlanFrom(const Plan& plan, const PlanParams& params, const PlanSource& source);
/// Reads plan.json and segmentation.ply of a plan folder. Throws core::InputError naming
/// the file when one is missing or they do not belong together.
JobPlan readJobPlan(const std::filesystem::path& planDir);

struct JobParams {
    std::string material = "pvc";      ///< machine::knownMaterials()
    int roughingTool = 1;              ///< tool id: the seed's 3 mm flat
    int finishingTool = 3;             ///< tool id: the seed's 1 mm ball
    double radialAllowance = 0.3;      ///< mm left by roughing beside the target (issue 4)
    double axialAllowance = 0.2;       ///< mm left by roughing above the target
    double clearance = 5.0;            ///< mm above the stock radius: every A turn happens there
    double gridCell = 0.25;            ///< mm: roughing and rest-stock grid
    double restResolution = 0.25;      ///< mm: tri-dexel cell of the rest-stock simulation
    double overlap = 0.5;              ///< mm: a chart's finishing region reaches this far beyond it
    double plungeRatio = 0.3;          ///< plunge/ramp feed as a fraction of the cutting feed
    /// Roughing stepdown and stepover from the tool library's cutting data for the material
    /// (setting --stepdown or --rough-stepover turns this off).
    bool libraryCutting = true;
    bool endSetups = true;             ///< mill the two ends after unclamping
    bool bottomFirst = true;           ///< which end is milled first (the second stands in the mold)
    /// Finish the side zone with one continuous rotary spiral (rotary.hpp) after the side
    /// setups' roughing, instead of one raster per side setup: no seams between charts,
    /// G93 feeds. Faces the radial tool cannot reach are reported as unreachable.
    bool rotaryFinishing = false;
    RoughingParams roughing;
    FinishingParams finishing;
    RotaryParams rotary;
};

/// Flags: material, roughing-tool, finishing-tool, allowance, axial-allowance, clearance,
/// grid-cell, rest-resolution, overlap, plunge-ratio, end-setups, bottom-first,
/// rotary-finishing; plus roughingParamTable(), finishingParamTable() and
/// rotaryParamTable() (see jobParameterInfos / setJobParameter).
const core::ParamTable<JobParams>& jobParamTable();
std::vector<core::ParamInfo> jobParameterInfos();
bool setJobParameter(JobParams& params, const std::string& name, const std::string& value);
std::map<std::string, std::string> jobParameterValues(const JobParams& params);

/// A rigid map from the stock frame to a setup's work coordinates: p_w = rotation p_s + offset.
struct Frame {
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    core::Vec3 offset = core::Vec3::Zero();
    core::Vec3 apply(const core::Vec3& p) const { return rotation * p + offset; }
    core::Vec3 inverse(const core::Vec3& p) const { return rotation.transpose() * (p - offset); }
};

struct Operation {
    std::string name;                 ///< "roughing", "finishing chart 3"
    machine::Tool tool;               ///< a copy: the job outlives the library
    double rpm = 0, feed = 0, plungeFeed = 0;  ///< rev/min, mm/min
    Toolpath path;                    ///< work coordinates of the setup
    double stepover = 0;              ///< mm
    std::vector<std::string> notes;
    /// The material before the operation, top per cell of the setup's grid (work frame; an
    /// upper bound of what is there): the program keeps its rapids out of it.
    HeightGrid stockBefore;
};

struct Setup {
    /// A rotary setup (JobParams::rotaryFinishing) is a Side whose program turns A while
    /// cutting (its operations' moves carry ToolpathMove::a); aDeg is then its start, 0.
    enum class Kind { Side, EndFirst, Mold, EndSecond } kind = Kind::Side;
    bool rotary = false;
    std::string name;                 ///< file stem part: "side-a090", "end-bottom"
    std::string title;                ///< "setup 2 of 6: A = 90 deg, charts 3, 5"
    double aDeg = 0;                  ///< A index (side setups), degrees in [0, 360)
    std::vector<int> charts;          ///< chart ids finished here
    Frame frame;                      ///< stock frame -> work coordinates
    std::vector<Operation> operations;
    gcode::Program program;           ///< neutral program (header estimate filled in)
    double estimatedSeconds = 0;      ///< motion planner estimate
    double unreachableArea = 0;       ///< mm^2 of the setup's chart faces the cutter cannot touch
    /// Mold only: how deep the part sits in the pocket, mm. Its program's work frame is the
    /// block (X Y = 0 at the centre, Z = 0 on the top face), which is not the stock: `frame`
    /// is the identity, and simulations of the stock skip this program.
    double moldDepth = 0;
    std::vector<std::string> mounting;  ///< how to clamp and zero, for the sheet and header
    std::vector<std::string> warnings;
};

struct JobTimings {
    double roughing = 0, finishing = 0, rest = 0, programs = 0, total = 0;  ///< s
};

struct Job {
    /// Model frame -> stock frame: p_s = modelToStock (p - modelCentre) + (L/2, 0, 0).
    Eigen::Matrix3d modelToStock = Eigen::Matrix3d::Identity();
    core::Vec3 modelCentre = core::Vec3::Zero();
    std::vector<Setup> setups;
    std::vector<std::string> warnings;
    double estimatedSeconds = 0;      ///< all programs
    double unreachableArea = 0;       ///< mm^2 of the model no finishing touches
    /// The faces behind unreachableArea: indices into JobPlan::model's faces (the plan's
    /// segmentation.ply, in its order), ascending, each once (job.json "unreachable_faces").
    std::vector<std::uint32_t> unreachableFaces;
    std::size_t dropSamples = 0;      ///< drop-cutter evaluations
    JobTimings timings;
    std::string machine, material;
};

/// Builds the job. Throws core::InputError for a stock that does not fit the machine
/// (rotary clearance, Z travel), a tool longer than the machine's Z, a tool without cutting
/// data for the material, a plan that does not fit its stock; core::Cancelled on cancel.
Job runJob(const JobPlan& plan, const JobParams& params, const machine::MachineProfile& machine,
           const machine::ToolLibrary& tools, core::Progress& progress);

/// Post options for this machine and dialect (tool change support, inverse time).
gcode::PostOptions postOptionsFor(const machine::MachineProfile& machine, gcode::Dialect dialect);

/// Writes DIR/NN-<setup>.<ext>, DIR/job.json and DIR/setup-sheet.html, each atomically.
/// Throws core::InputError when a program cannot be written in `dialect` (GRBL 1.1 and a
/// side setup: no A axis), core::OutputError on write failure.
void writeJob(const Job& job, const JobPlan& plan, const JobParams& params, gcode::Dialect dialect,
              const machine::MachineProfile& machine, const std::filesystem::path& dir);

/// Face indices as job.json writes them ("unreachable_faces.ranges"): ascending runs,
/// "first-last" (inclusive) or "index" for a run of one, joined by ","; "" when empty.
/// Precondition: `faces` ascending without repeats.
std::string formatFaceRanges(const std::vector<std::uint32_t>& faces);
/// The inverse: every index < faceCount, runs ascending and not overlapping; otherwise an
/// error message (what and where in the text) instead of a value.
std::optional<std::vector<std::uint32_t>> parseFaceRanges(const std::string& text, std::size_t faceCount,
                                                          std::string* error = nullptr);

/// job.json text (deterministic: no timings). "unreachable_faces": {"face_count": the plan
/// model's faces, "ranges": formatFaceRanges(Job::unreachableFaces)}.
std::string jobJson(const Job& job, const JobPlan& plan, const JobParams& params, gcode::Dialect dialect,
                    const std::vector<std::string>& programFiles);

} // namespace fresa::cam
