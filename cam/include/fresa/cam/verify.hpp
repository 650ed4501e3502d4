// Fresa — verification of a whole job: simulate every program on one stock, compare with the model (issue 5).
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// What it does (ARCHITECTURE.md "the main flow", last step; STYLE.md 6 "one move
// pipeline"): each program of a job folder is parsed back (gcode::parseFile) and run
// through the interpreter (gcode::interpret), and its canonical moves cut one tri-dexel
// stock (dexel_stock.hpp) in the job's setup order, so the material state carries from
// setup to setup as on the machine (seed A.3.5: all side setups on the clamped cylinder,
// then the two ends after unclamping, Fig. A.3). The simulated part is compared with the
// plan's model, vertex by vertex (signedDeviation).
//
// Frames (job.hpp): side setups turn the stock by the program's A word (a stock point p_s
// is at Rx(A) p_s in work coordinates); end setups are 3-axis with p_w = frame.rotation p_s +
// frame.offset and the tool along +Z. Programs use no work offsets: their coordinates are
// the work coordinates. Each program starts with the tool parked `parkHeight` mm above the
// stock's highest point (work frame) at work X = Y = 0, A as the previous program left it.
//
// Checks, each with the program file and the 1-based line of the block:
//  - rapid through material: a G0 (or G28/G30 leg) whose flute sweep removes more than
//    `crashVolume` mm^3 (the stock is cut by it, as the machine would);
//  - cut above the flutes: the non-cutting part of the tool (shank diameter, from the
//    flute length up to the stick-out) meets more than `crashVolume` of material;
//  - holder contact: the holder (holder diameter and length, above the stick-out) does;
//  - outside the travel: per program, the extent (max - min) of the positions along X, Y
//    or Z exceeds the machine's travel; side setups also need the Z range within the
//    height of the rotation axis above the table and the Z travel above it;
//  - A outside its limits (profiles whose A is not continuous);
//  - spindle off while cutting (material removed with the spindle stopped);
//  - program errors: the parser's and the interpreter's, among them a G1 with feed 0
//    ("feed 0" of the issue) and unknown codes; a tool number the job does not list.
// Every finding is a failure.
//
// Pass rule (the quality target): no finding, the deepest gouge (material removed
// inside the model, negative deviation) no deeper than `maxGouge` (0.02 mm), and at least
// `minWithinShare` (98 %) of the reachable surface within +-tolerance. "Reachable": the
// model faces the job does not declare unreachable (job.json "unreachable_faces": faces of
// the plan's segmentation.ply no setup's finishing touches). Each vertex carries a third of
// each of its faces' areas; the share of the declared faces is left out of the reachable
// surface, so the share is withinArea(reachable part) / reachableArea. Leftover on declared
// faces is "declared", leftover elsewhere is a real miss. An older job.json without the
// faces (or a --model whose face count differs): the declared unreachable AREA is taken out
// of the surface instead (as if all of it were leftover), the leftover beyond it is the
// real miss, and a note says so.
#pragma once

#include "fresa/cam/dexel_stock.hpp"
#include "fresa/core/mesh.hpp"
#include "fresa/core/params.hpp"
#include "fresa/core/progress.hpp"
#include "fresa/gcode/parser.hpp"
#include "fresa/machine/profile.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace fresa::cam {

struct VerifyParams {
    double resolution = 0.05;      ///< mm, tri-dexel ray spacing (issue 5: 0.05 mm for a 72 mm stock)
    double tolerance = 0.1;        ///< mm, |deviation| counted as within tolerance
    double maxGouge = 0.02;        ///< mm, deepest gouge that still passes
    double minWithinShare = 98.0;  ///< %, of the reachable surface within +-tolerance
    double chordTolerance = 0.01;  ///< mm, helix chords of A moves (DexelStock::cut)
    double searchDistance = 3.0;   ///< mm, deviation search each way along the normal (clamped beyond)
    double crashVolume = 1e-3;     ///< mm^3 of material met by a rapid, shank or holder that is a crash
    double collisionSpacing = 0.2; ///< mm, ray sampling of the shank check
    double holderSpacing = 1.0;    ///< mm, ray sampling of the holder check (a 19 mm holder: contacts < 1 mm wide may pass)
    double parkHeight = 10.0;      ///< mm above the stock where each program starts
    double meshCell = 0.2;         ///< mm, cell of simulated.stl (at least the resolution)
    int imageSize = 400;           ///< px, side of each view in the pictures
    /// Gouge readings between maxGouge and maxGouge + 1.5 resolution re-measured, the
    /// deepest first, each on a local stock ten times finer cut by the moves within reach
    /// (0: none). Features finer than the rays (sharp ridges, rims) otherwise read up to
    /// about one ray spacing deep as gouged; deeper readings are gouges either way.
    int remeasureGouges = 256;
};

/// Flags: resolution, tolerance, max-gouge, min-within, chord-tolerance, search-distance, remeasure-gouges,
/// crash-volume, collision-spacing, holder-spacing, park-height, mesh-cell, image-size.
const core::ParamTable<VerifyParams>& verifyParamTable();

/// A tool of the job (job.json "tools").
struct VerifyTool {
    int id = 0;
    std::string name;
    SimCutter cutter;               ///< diameter, corner radius, flute length, shank diameter (mm)
    double stickout = 0;            ///< mm from the tip to the holder
    double holderDiameter = 0;      ///< mm (0: no holder check)
    double holderLength = 0;        ///< mm
};

/// A setup of the job (job.json "setups") with its program.
struct VerifySetup {
    int index = 0;                  ///< 1-based
    std::string name;               ///< "side-a090"
    std::string file;               ///< program file name in the job folder
    enum class Kind { Side, EndFirst, EndSecond } kind = Kind::Side;
    double aDeg = 0;                ///< side setups: A index, degrees
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< stock -> work (ends)
    core::Vec3 offset = core::Vec3::Zero();                   ///< mm (ends)
    std::vector<int> charts;        ///< chart ids finished here
    double unreachableArea = 0;     ///< mm^2 declared by the job
    gcode::ParseResult program;     ///< the parsed program
};

struct VerifyInput {
    double stockDiameter = 0, stockLength = 0;  ///< mm, the cylinder (axis +X, x in [0, length])
    core::Mesh model;               ///< the target in the stock frame, mm, closed triangles
    std::vector<VerifyTool> tools;
    std::vector<VerifySetup> setups;  ///< in machining order (the mold, cut in its own block, is left out)
    /// job.json's "unreachable_area_mm2" (mm^2 no setup's finishing reaches), or -1 when the
    /// job does not say: then the setups' figures are summed.
    double declaredUnreachable = -1;
    /// job.json's "unreachable_faces": faces of the plan's model (segmentation.ply face
    /// order, which `model` keeps) no finishing reaches, ascending; they refer to a model
    /// of `unreachableFacesOf` faces. Older jobs do not list them (hasUnreachableFaces
    /// false): runVerify then falls back to the area rule (top of this file).
    bool hasUnreachableFaces = false;
    std::size_t unreachableFacesOf = 0;
    std::vector<std::uint32_t> unreachableFaces;
    std::optional<machine::MachineProfile> machine;  ///< travel and A limits (none: not checked)
    std::string machineName;        ///< as job.json names it
    std::string modelFile;          ///< where the model came from, for the report
};

/// Reads DIR/job.json, the programs it lists, and the model: `modelFile` when given (a
/// mesh in the same frame as the plan's segmentation.ply, mm), else PLAN_DIR/segmentation.ply
/// with PLAN_DIR from "plan_dir" (relative to DIR or absolute); the model is mapped to the
/// stock frame with "model_to_stock". The machine profile named by "machine" is loaded
/// from `resourcesDir` when given and found (else the travel checks are skipped and the
/// result says so). Throws core::InputError naming the file and field on any problem.
VerifyInput readVerifyInput(const std::filesystem::path& jobDir, const std::filesystem::path& modelFile = {},
                            const std::filesystem::path& resourcesDir = {});

struct VerifyFinding {
    enum class Kind { RapidThroughMaterial, CutAboveFlutes, HolderContact, OutsideTravel, ALimit, SpindleOff, ProgramError };
    Kind kind = Kind::ProgramError;
    int setup = 0;                  ///< 1-based setup index
    std::string program;            ///< program file name
    int line = 0;                   ///< 1-based line of the block (0: the whole program)
    std::string message;
    double volume = 0;              ///< mm^3 involved (material checks)
    core::Vec3 where = core::Vec3::Zero();  ///< stock frame, mm: the move's end (tool tip)
    bool hasWhere = false;
};
const char* findingKindName(VerifyFinding::Kind kind);  ///< "rapid-through-material", ...

/// Leftover (deviation > tolerance) by the setup whose milling direction is closest to the
/// surface normal: where a skipped or short program shows.
struct LeftoverRegion {
    int setup = 0;                  ///< 1-based
    std::string name;
    double area = 0;                ///< mm^2
    double declaredUnreachable = 0; ///< mm^2, the job's own figure for that setup
    double realArea = 0;            ///< mm^2 of `area` not on declared-unreachable faces (a real miss)
    core::Vec3 centroid = core::Vec3::Zero();  ///< stock frame, mm (area-weighted)
    double maxDeviation = 0;        ///< mm
};

struct VerifyProgramStats {
    std::string program;
    std::size_t moves = 0;          ///< canonical moves (arcs as chords)
    double removedVolume = 0;       ///< mm^3
    double seconds = 0;             ///< simulation wall time (not written to verify.json)
};

struct VerifyResult {
    bool passed = false;
    std::vector<VerifyFinding> findings;            ///< at most 100 per kind and program
    std::array<std::size_t, 7> findingCounts{};     ///< all of them, by Kind
    std::vector<VerifyProgramStats> programs;
    std::size_t moves = 0;
    double stockVolume = 0, finalVolume = 0;        ///< mm^3
    std::size_t memoryBytes = 0;                    ///< of the dexel stock at the end
    // Deviation (per model vertex, area = 1/3 of its faces' areas).
    std::vector<double> deviation;                  ///< mm, per model vertex (> 0 leftover)
    std::vector<double> vertexArea;                 ///< mm^2
    double surfaceArea = 0, withinArea = 0, gougeArea = 0, leftoverArea = 0;  ///< mm^2
    /// mm^2: the area of the declared faces on the model (face rule), else job.json's figure
    double declaredUnreachable = 0;
    bool reachByFaces = false;                      ///< the face rule was used (else the area rule)
    double reachableArea = 0;                       ///< mm^2, surface not on declared faces (area rule: surface - declared)
    double reachableWithinArea = 0;                 ///< mm^2 of it within tolerance
    double declaredLeftoverArea = 0;                ///< mm^2 of leftover on declared faces (area rule: min(leftover, declared))
    double realLeftoverArea = 0;                    ///< mm^2 of leftover elsewhere: the real misses
    double withinShare = 0;                         ///< %, of the whole surface
    double reachableWithinShare = 0;                ///< %, reachableWithinArea / reachableArea
    double maxGouge = 0;                            ///< mm, >= 0 (depth of the deepest gouge)
    double maxLeftover = 0;                         ///< mm, >= 0
    core::Vec3 maxGougeAt = core::Vec3::Zero();     ///< stock frame
    std::vector<double> histogramEdges;             ///< mm, ascending; bins between them, two open ends
    std::vector<double> histogramArea;              ///< mm^2, edges.size() + 1 bins
    std::vector<LeftoverRegion> leftover;           ///< per setup with leftover, by setup
    std::vector<std::string> notes;                 ///< what was not checked and why
    core::Mesh simulated;                           ///< the simulated part, stock frame (meshCell)
};

/// Simulates and compares (see the top of this file). Progress stages "simulating
/// <program>", "meshing", "deviation"; cancellable. Throws core::UsageError for parameters
/// out of range (verifyParamTable), core::InputError for an input without setups or model.
VerifyResult runVerify(const VerifyInput& input, const VerifyParams& params, core::Progress& progress);

/// verify.json (deterministic: no timings).
std::string verifyJson(const VerifyInput& input, const VerifyParams& params, const VerifyResult& result);

/// Writes DIR/verify.json, DIR/simulated.stl, DIR/deviation.ply (the model in the stock
/// frame with the per-vertex deviation, mm, as the PLY vertex "scalar"), DIR/report.html and
/// its PNG pictures (part.png, deviation.png, findings.png), each atomically. Throws
/// core::OutputError.
void writeVerifyReport(const VerifyInput& input, const VerifyParams& params, const VerifyResult& result,
                       const std::filesystem::path& dir);

/// A verification read back from the folder writeVerifyReport wrote.
struct VerifyReport {
    VerifyParams params;
    VerifyResult result;  ///< the figures as verify.json rounds them (1e-6); no timings
    std::string model, machine;  ///< verify.json "model" and "machine"
};

/// Reads DIR/verify.json (format "fresa-verify", version 1), DIR/simulated.stl and
/// DIR/deviation.ply back into the result: every figure, the histogram, the leftover by
/// setup, the findings with their counts, the notes, the simulated part and the per-vertex
/// deviation (VerifyResult::vertexArea stays empty). A folder without deviation.ply (written
/// by an older Fresa) reads with an empty deviation. Throws core::InputError naming the file
/// and the field for a missing or malformed file, another format or a newer version.
VerifyReport readVerifyReport(const std::filesystem::path& dir);

/// RGB image, row-major from the top, 3 bytes a pixel.
struct Image {
    int width = 0, height = 0;
    std::vector<unsigned char> rgb;
};
/// PNG file bytes of `image` (libpng, 8-bit RGB, no timestamp: deterministic).
std::string encodePng(const Image& image);
/// Orthographic z-buffer rendering of `mesh` seen along -viewDir (viewDir points to the
/// viewer, unit), `up` the image's up direction; Lambert shading by face normal with a
/// light from the viewer; per-vertex colours (RGB 0..1, one per vertex) or grey when empty.
/// The sphere (centre, radius > 0 mm) fills the image (size x size px, size in [16, 4096]).
Image renderMesh(const core::Mesh& mesh, const std::vector<Eigen::Vector3f>& vertexColour, const core::Vec3& viewDir,
                 const core::Vec3& up, const core::Vec3& centre, double radius, int size);

} // namespace fresa::cam
