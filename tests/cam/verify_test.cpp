// Tests of job verification: synthetic job folders with known answers (turned cylinder + faced end).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/verify.hpp"

#include "fresa/cam/job.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <numeric>
#include <optional>
#include <sstream>

namespace fresa::cam {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = std::numbers::pi;

/// Closed cylinder about +X from x0 to x1, radius r (stock frame), outward; each cap is
/// `capRings` concentric rings round its centre (so that most cap vertices have axial
/// normals). Labels: side 0, x0 cap 1, x1 cap 2.
core::Mesh xCylinder(double r, double x0, double x1, int segments, int rings, int capRings = 8)
{
    core::Mesh m;
    for (int k = 0; k < rings; ++k)
        for (int i = 0; i < segments; ++i) {
            const double phi = 2 * kPi * i / segments;
            m.addVertex(core::Vec3(x0 + (x1 - x0) * k / (rings - 1), r * std::cos(phi), r * std::sin(phi)));
        }
    auto v = [&](int k, int i) { return static_cast<core::Index>(k * segments + (i % segments)); };
    std::vector<std::int32_t> labels;
    for (int k = 0; k + 1 < rings; ++k)
        for (int i = 0; i < segments; ++i) {
            m.addTriangle(v(k, i), v(k, i + 1), v(k + 1, i + 1));
            m.addTriangle(v(k, i), v(k + 1, i + 1), v(k + 1, i));
            labels.insert(labels.end(), {0, 0});
        }
    for (int cap = 0; cap < 2; ++cap) {
        const double x = cap == 0 ? x0 : x1;
        const core::Index rim = static_cast<core::Index>(cap == 0 ? 0 : (rings - 1) * segments);
        // ring j (0 = rim ... capRings - 1 innermost), then the centre.
        std::vector<core::Index> ringStart{rim};
        for (int j = 1; j < capRings; ++j) {
            ringStart.push_back(static_cast<core::Index>(m.vertexCount()));
            const double rr = r * (capRings - j) / capRings;
            for (int i = 0; i < segments; ++i) {
                const double phi = 2 * kPi * i / segments;
                m.addVertex(core::Vec3(x, rr * std::cos(phi), rr * std::sin(phi)));
            }
        }
        const core::Index centre = m.addVertex(core::Vec3(x, 0, 0));
        auto rv = [&](int j, int i) { return static_cast<core::Index>(ringStart[j] + (i % segments)); };
        auto tri = [&](core::Index a, core::Index b, core::Index c) {
            // Cap x0 faces -X, cap x1 faces +X: (i -> i+1) runs counter-clockwise seen from +X.
            if (cap == 0) m.addTriangle(a, c, b);
            else m.addTriangle(a, b, c);
            labels.push_back(cap + 1);
        };
        for (int j = 0; j + 1 < capRings; ++j)
            for (int i = 0; i < segments; ++i) {
                tri(rv(j, i), rv(j, i + 1), rv(j + 1, i + 1));
                tri(rv(j, i), rv(j + 1, i + 1), rv(j + 1, i));
            }
        for (int i = 0; i < segments; ++i) tri(rv(capRings - 1, i), rv(capRings - 1, i + 1), centre);
    }
    m.faceAttr.label = labels;
    m.units = core::Unit::Millimetre;
    return m;
}

/// The side program: a 4 mm flat turns the 20 mm stock down to radius `radius` (tip at
/// Z = radius) in passes every 2 mm along X, one full A turn each. `extra` is inserted
/// after the first pass (its line numbers are known from `extraLine`).
std::string sideProgram(double radius, const std::string& extra = "", int* extraLine = nullptr)
{
    std::ostringstream o;
    int line = 0;
    auto put = [&](const std::string& s) {
        o << s << "\n";
        ++line;
    };
    put("%");
    put("(side: turn to radius " + std::to_string(radius) + ")");
    put("G21 G90 G94");
    put("T1 M6");
    put("S16000 M3");
    put("G0 Z12");
    for (int x = 0; x <= 30; x += 2) {
        put("G0 X" + std::to_string(x) + " Y0 A0");
        put("G1 Z" + core::formatNumber(radius) + " F300");
        put("G1 A360 F3000");
        put("G0 Z12");
        if (x == 0 && !extra.empty()) {
            if (extraLine) *extraLine = line + 1;
            put(extra);
        }
    }
    put("M5");
    put("M30");
    return o.str();
}

/// The end program: the x = 30 end faced down to x = 29 (work Z = -depth), rows every 3 mm.
std::string endProgram(double depth)
{
    std::ostringstream o;
    o << "%\n(end: face " << depth << " mm)\nG21 G90 G94\nT1 M6\nS16000 M3\nG0 X-12 Y-12\nG0 Z2\n";
    o << "G1 Z" << core::formatNumber(-depth) << " F300\n";
    bool right = true;
    for (int y = -12; y <= 12; y += 3) {
        o << "G1 Y" << y << "\n";
        o << "G1 X" << (right ? 12 : -12) << "\n";
        right = !right;
    }
    o << "G0 Z10\nM5\nM30\n";
    return o.str();
}

struct JobSpec {
    std::string side = sideProgram(8.0);
    std::string end = endProgram(1.0);
    double flute = 5.0, stickout = 15.0, holderDiameter = 19.0;
    double endUnreachable = 0.0;
    /// job.json "unreachable_faces.ranges" (faces of the model below); nullopt: a job.json
    /// of an older Fresa without the field. `facesOf`: its face_count (0: the model's).
    std::optional<std::string> unreachableFaces = std::string();
    std::size_t facesOf = 0;
    std::string machine = "stepcraft-2840-4th-axis";
};

core::Mesh jobModel() { return xCylinder(8.0, 0.0, 29.0, 96, 30); }

/// The faces of jobModel() with `label` (0 side, 1 the x = 0 cap, 2 the x = 29 cap) as
/// ranges, and their area.
std::string facesLabelled(int label, double* area = nullptr)
{
    const core::Mesh m = jobModel();
    std::vector<std::uint32_t> faces;
    double a = 0;
    for (std::size_t f = 0; f < m.faceCount(); ++f)
        if (m.faceAttr.label[f] == label) {
            faces.push_back(static_cast<std::uint32_t>(f));
            a += 0.5 * m.faceVectorArea(f).norm();  // Newell: twice the area
        }
    if (area) *area = a;
    return formatFaceRanges(faces);
}

/// A job folder: stock 20 x 30 mm, model = cylinder r 8 over x in [0, 29] (plan/segmentation.ply,
/// model frame = stock frame shifted by 10 mm along X), a side setup and an end setup.
void writeJobFolder(const fs::path& dir, const JobSpec& spec)
{
    fs::create_directories(dir / "plan");
    core::Mesh model = jobModel();
    for (auto& v : model.vertices) v.x() -= 10.0;  // model frame: the offset below maps it back
    core::writeMesh(model, dir / "plan" / "segmentation.ply");
    std::ofstream(dir / "01-side-a000.tap") << spec.side;
    std::ofstream(dir / "02-end-top.tap") << spec.end;
    std::ostringstream j;
    j << R"({"format": "fresa-job", "version": 1, "machine": ")" << spec.machine << R"(", "plan_dir": "plan",
"stock": {"diameter_mm": 20, "length_mm": 30},
"model_to_stock": {"rotation": [[1,0,0],[0,1,0],[0,0,1]], "centre_mm": [0,0,0], "offset_mm": [10,0,0]},
"tools": [{"id": 1, "name": "flat 4", "type": "flat", "diameter_mm": 4, "corner_radius_mm": 0, "flute_length_mm": )"
      << spec.flute << R"(, "stickout_mm": )" << spec.stickout << R"(, "shank_diameter_mm": 4, "holder_diameter_mm": )"
      << spec.holderDiameter << R"(, "holder_length_mm": 25}],
"setups": [
 {"index": 1, "name": "side-a000", "file": "01-side-a000.tap", "kind": "side", "a_deg": 0, "charts": [0],
  "frame": {"rotation": [[1,0,0],[0,1,0],[0,0,1]], "offset_mm": [0,0,0]}, "unreachable_area_mm2": 0},
 {"index": 2, "name": "end-top", "file": "02-end-top.tap", "kind": "end-first", "a_deg": null, "charts": [2],
  "frame": {"rotation": [[0,1,0],[0,0,1],[1,0,0]], "offset_mm": [0,0,-30]}, "unreachable_area_mm2": )"
      << spec.endUnreachable << "}]";
    if (spec.unreachableFaces)
        j << R"(, "unreachable_faces": {"face_count": )" << (spec.facesOf ? spec.facesOf : model.faceCount())
          << R"(, "ranges": ")" << *spec.unreachableFaces << "\"}";
    j << "}\n";
    std::ofstream(dir / "job.json") << j.str();
}

/// The synthetic model's sharp rims coincide with sharp edges of the machined material;
/// there the deviation along the (diagonal) vertex normal is only known to about one
/// resolution (signedDeviation classifies by rays spaced `resolution`): the gouge limit of
/// these tests is 1.5 resolutions, and the tests check that the deep gouges are on the rims.
VerifyParams fastParams(double resolution = 0.1)
{
    VerifyParams p;
    p.maxGouge = 1.5 * resolution;
    p.resolution = resolution;
    p.chordTolerance = 0.02;
    p.meshCell = 0.4;
    p.imageSize = 64;
    return p;
}

VerifyResult verifyFolder(const fs::path& dir, const VerifyParams& p = fastParams())
{
    const VerifyInput in = readVerifyInput(dir, {}, test::sourceDir() / "resources");
    core::NullProgress progress;
    return runVerify(in, p, progress);
}

std::size_t count(const VerifyResult& r, VerifyFinding::Kind k) { return r.findingCounts[static_cast<int>(k)]; }

TEST(Verify, GoodJobPassesWithinTolerance)
{
    test::TempDir tmp;
    writeJobFolder(tmp.path(), {});
    const VerifyInput in = readVerifyInput(tmp.path(), {}, test::sourceDir() / "resources");
    ASSERT_TRUE(in.machine.has_value());
    ASSERT_EQ(in.setups.size(), 2u);
    EXPECT_NEAR(in.model.bounds().min.x(), 0.0, 1e-12);  // model_to_stock applied
    core::NullProgress progress;
    const VerifyResult r = runVerify(in, fastParams(), progress);
    for (const auto& f : r.findings) ADD_FAILURE() << f.program << ":" << f.line << ": " << f.message;
    EXPECT_TRUE(r.passed);
    EXPECT_GE(r.reachableWithinShare, 99.0);
    EXPECT_LE(r.maxGouge, 0.12) << r.maxGougeAt.transpose();
    // Away from the rims the turned and faced surfaces are exact to the chord tolerance.
    const VerifyInput& m = in;
    for (std::size_t v = 0; v < m.model.vertexCount(); ++v) {
        const core::Vec3& p = m.model.vertices[v];
        if (p.x() > 0.5 && p.x() < 28.5 && std::hypot(p.y(), p.z()) > 7.9) {
            ASSERT_NEAR(r.deviation[v], 0.0, 0.03) << p.transpose();
        }
        if (std::abs(p.x() - 29) < 1e-9 && std::hypot(p.y(), p.z()) < 7.5) {
            ASSERT_NEAR(r.deviation[v], 0.0, 0.03) << p.transpose();
        }
    }
    // Stock pi 10^2 30 minus the part pi 8^2 29: the removed volume is known.
    const double removed = r.stockVolume - r.finalVolume;
    const double expected = kPi * 100 * 30 - kPi * 64 * 29;
    EXPECT_NEAR(removed, expected, 0.01 * expected);
    EXPECT_NEAR(r.surfaceArea, 2 * kPi * 8 * 29 + 2 * kPi * 64, 0.01 * (2 * kPi * 8 * 29 + 2 * kPi * 64));
    ASSERT_EQ(r.programs.size(), 2u);
    EXPECT_GT(r.programs[1].removedVolume, 0.9 * kPi * 64);  // the end facing removed the last mm
    EXPECT_FALSE(r.simulated.empty());

    // Outputs: deterministic verify.json, STL, pictures and the report.
    writeVerifyReport(in, fastParams(), r, tmp / "out");
    const auto slurp = [](const fs::path& p) {
        std::ifstream f(p, std::ios::binary);
        return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    };
    const std::string json = slurp(tmp / "out" / "verify.json");
    EXPECT_NE(json.find("\"passed\": true"), std::string::npos);
    for (const char* png : {"part.png", "deviation.png", "findings.png"})
        EXPECT_EQ(slurp(tmp / "out" / png).substr(1, 3), "PNG") << png;
    EXPECT_NE(slurp(tmp / "out" / "report.html").find("PASSED"), std::string::npos);
    EXPECT_EQ(core::readMesh(tmp / "out" / "simulated.stl").faceCount(), r.simulated.faceCount());
}

// The rims of the turned and faced cylinder are sharp edges of both the model and the
// machined material: at 0.1 mm rays their diagonal normals read as gouged by up to half
// a cell although no move cuts inside the model. Re-measured on local stocks ten times
// finer, they meet a 0.03 mm limit; without it they fail it.
TEST(Verify, GougeReadingsOnSharpRimsAreReMeasuredFiner)
{
    test::TempDir tmp;
    writeJobFolder(tmp.path(), {});
    VerifyParams p = fastParams(0.1);
    p.maxGouge = 0.03;
    p.remeasureGouges = 0;
    const VerifyResult coarse = verifyFolder(tmp.path(), p);
    EXPECT_GT(coarse.maxGouge, 0.03);
    EXPECT_FALSE(coarse.passed);
    p.remeasureGouges = VerifyParams{}.remeasureGouges;
    const VerifyResult fine = verifyFolder(tmp.path(), p);
    EXPECT_LE(fine.maxGouge, 0.03) << fine.maxGougeAt.transpose();
    EXPECT_TRUE(fine.passed);
    bool noted = false;
    for (const auto& n : fine.notes) noted = noted || n.find("re-measured") != std::string::npos;
    EXPECT_TRUE(noted);
    // Only gouge readings change: every other vertex keeps its reading.
    std::size_t changed = 0;
    for (std::size_t v = 0; v < coarse.deviation.size(); ++v)
        if (fine.deviation[v] != coarse.deviation[v]) {
            ++changed;
            EXPECT_LT(coarse.deviation[v], -0.03);
        }
    EXPECT_GT(changed, 0u);
    EXPECT_LE(changed, static_cast<std::size_t>(p.remeasureGouges));
}

// A real gouge stays one when re-measured: the side turned 0.1 mm below the model.
TEST(Verify, ReMeasuredRealGougeStays)
{
    test::TempDir tmp;
    JobSpec spec;
    spec.side = sideProgram(7.9);
    writeJobFolder(tmp.path(), spec);
    VerifyParams p = fastParams(0.1);
    p.maxGouge = 0.03;
    p.remeasureGouges = 64;
    const VerifyResult r = verifyFolder(tmp.path(), p);
    EXPECT_FALSE(r.passed);
    EXPECT_GE(r.maxGouge, 0.09);
    const VerifyInput in = readVerifyInput(tmp.path());
    for (std::size_t v = 0; v < in.model.vertexCount(); ++v) {
        const core::Vec3& q = in.model.vertices[v];
        if (q.x() > 0.5 && q.x() < 28.5 && std::hypot(q.y(), q.z()) > 7.9) {
            ASSERT_NEAR(r.deviation[v], -0.1, 0.02) << q.transpose();
        }
    }
}

TEST(Verify, SetupShiftedHalfAMillimetreDownGouges)
{
    test::TempDir tmp;
    JobSpec spec;
    spec.side = sideProgram(7.5);
    writeJobFolder(tmp.path(), spec);
    const VerifyResult r = verifyFolder(tmp.path(), fastParams(0.2));
    EXPECT_FALSE(r.passed);
    EXPECT_GE(r.maxGouge, 0.45);
    EXPECT_LE(r.maxGouge, 0.5 * std::sqrt(2.0) + 0.2);  // along the rims' diagonal normals
    const VerifyInput in = readVerifyInput(tmp.path());
    for (std::size_t v = 0; v < in.model.vertexCount(); ++v) {
        const core::Vec3& p = in.model.vertices[v];
        if (p.x() > 0.5 && p.x() < 28.5 && std::hypot(p.y(), p.z()) > 7.9) {
            ASSERT_NEAR(r.deviation[v], -0.5, 0.03) << p.transpose();
        }
    }
    EXPECT_GT(r.gougeArea, 0.9 * 2 * kPi * 8 * 27);
    EXPECT_LT(r.reachableWithinShare, 50.0);
}

TEST(Verify, RapidThroughTheStockIsReportedWithItsLine)
{
    test::TempDir tmp;
    JobSpec spec;
    int line = 0;
    spec.side = sideProgram(8.0, "G0 X15 Z5\nG0 Z12", &line);
    writeJobFolder(tmp.path(), spec);
    const VerifyResult r = verifyFolder(tmp.path(), fastParams(0.2));
    // Deterministic: the same figures, bit for bit, from a second run.
    const VerifyInput in = readVerifyInput(tmp.path(), {}, test::sourceDir() / "resources");
    EXPECT_EQ(verifyJson(in, fastParams(0.2), r), verifyJson(in, fastParams(0.2), verifyFolder(tmp.path(), fastParams(0.2))));
    EXPECT_FALSE(r.passed);
    ASSERT_EQ(count(r, VerifyFinding::Kind::RapidThroughMaterial), 1u);
    const auto it = std::find_if(r.findings.begin(), r.findings.end(),
                                 [](const auto& f) { return f.kind == VerifyFinding::Kind::RapidThroughMaterial; });
    ASSERT_NE(it, r.findings.end());
    EXPECT_EQ(it->program, "01-side-a000.tap");
    EXPECT_EQ(it->line, line);
    EXPECT_GT(it->volume, 10.0);
    EXPECT_NEAR(it->where.x(), 15.0, 1e-9);
    // The next line's plunge back to Z 12 is a rapid inside the slot the first one cut:
    // nothing more to report.
}

TEST(Verify, SkippedSetupLeavesLeftoverAndTheReportSaysWhere)
{
    test::TempDir tmp;
    JobSpec spec;
    spec.end = "%\n(end setup skipped)\nM30\n";
    writeJobFolder(tmp.path(), spec);
    const VerifyResult r = verifyFolder(tmp.path(), fastParams(0.2));
    EXPECT_FALSE(r.passed);
    EXPECT_EQ(std::accumulate(r.findingCounts.begin(), r.findingCounts.end(), std::size_t{0}), 0u);
    // The end cap (pi 8^2) still has 1 mm of stock on it, facing the end setup.
    ASSERT_FALSE(r.leftover.empty());
    const auto& big = *std::max_element(r.leftover.begin(), r.leftover.end(),
                                        [](const auto& a, const auto& b) { return a.area < b.area; });
    EXPECT_EQ(big.setup, 2);
    EXPECT_EQ(big.name, "end-top");
    EXPECT_NEAR(big.area, kPi * 64, 0.15 * kPi * 64);
    EXPECT_NEAR(big.centroid.x(), 29.0, 0.2);
    EXPECT_NEAR(big.centroid.y(), 0.0, 0.2);
    EXPECT_NEAR(big.maxDeviation, 1.0, 0.05);
    EXPECT_LT(r.leftoverArea - big.area, 10.0);
    EXPECT_LE(r.maxGouge, 0.25);

    // An older job.json (no unreachable_faces) that declares that area unreachable: the
    // area rule takes it out of the surface, the reachable share passes, and a note says
    // which rule was used.
    spec.endUnreachable = kPi * 64 * 1.05;
    spec.unreachableFaces.reset();
    writeJobFolder(tmp.path(), spec);
    const VerifyResult declared = verifyFolder(tmp.path(), fastParams(0.2));
    EXPECT_FALSE(declared.reachByFaces);
    EXPECT_LT(declared.withinShare, 98.0);
    EXPECT_GE(declared.reachableWithinShare, 98.0);
    EXPECT_TRUE(declared.passed);
    EXPECT_NEAR(declared.reachableArea, std::max(declared.surfaceArea - kPi * 64 * 1.05, declared.withinArea), 1e-9);
    EXPECT_NEAR(declared.declaredLeftoverArea, std::min(declared.leftoverArea, kPi * 64 * 1.05), 1e-9);
    EXPECT_NEAR(declared.realLeftoverArea, declared.leftoverArea - declared.declaredLeftoverArea, 1e-9);
    ASSERT_EQ(declared.notes.size(), 1u);
    EXPECT_NE(declared.notes[0].find("does not list the unreachable faces"), std::string::npos) << declared.notes[0];
}

TEST(Verify, DeclaredUnreachableFacesAreLeftOutOfTheReachableShare)
{
    // The end setup is skipped: the x = 29 cap keeps 1 mm of stock. The job lists exactly
    // that cap's faces as unreachable (and, to show the figure is not used, declares 0 mm^2).
    test::TempDir tmp;
    JobSpec spec;
    spec.end = "%\n(end setup skipped)\nM30\n";
    double capArea = 0, otherCap = 0, side = 0;
    spec.unreachableFaces = facesLabelled(2, &capArea);
    facesLabelled(1, &otherCap);
    facesLabelled(0, &side);
    writeJobFolder(tmp.path(), spec);
    const VerifyResult r = verifyFolder(tmp.path(), fastParams(0.2));
    EXPECT_TRUE(r.reachByFaces);
    EXPECT_TRUE(r.notes.empty()) << r.notes[0];
    EXPECT_NEAR(r.declaredUnreachable, capArea, 1e-9);
    // The reachable surface is exactly the side and the other cap.
    EXPECT_NEAR(r.reachableArea, side + otherCap, 1e-9);
    EXPECT_NEAR(r.surfaceArea, side + otherCap + capArea, 1e-9);
    // The cap is leftover (1 mm of stock), and it is declared, but for the rim vertices
    // (their diagonal normal leaves the material at once: within tolerance), whose share of
    // the cap is at most 2/3 of the outer ring of cap triangles (radii 8 and 7 mm); the real
    // misses are at most the side's share of the rim (half a 1 mm ring of the side).
    const double rimShare = 2.0 / 3.0 * kPi * (64 - 49);
    EXPECT_LE(r.declaredLeftoverArea, capArea + 1e-9);
    EXPECT_GE(r.declaredLeftoverArea, capArea - rimShare);
    EXPECT_GE(r.realLeftoverArea, 0.0);
    EXPECT_LE(r.realLeftoverArea, 0.5 * 2 * kPi * 8 * 1.0 + 1e-6);
    EXPECT_NEAR(r.declaredLeftoverArea + r.realLeftoverArea, r.leftoverArea, 1e-9);
    double regionsReal = 0;
    for (const auto& l : r.leftover) regionsReal += l.realArea;
    EXPECT_NEAR(regionsReal, r.realLeftoverArea, 1e-9);
    // Share of the reachable surface: the rim's side share is all that is missed there.
    EXPECT_NEAR(r.reachableWithinShare, 100.0 * r.reachableWithinArea / r.reachableArea, 1e-12);
    EXPECT_LE(r.reachableWithinArea, r.reachableArea - r.realLeftoverArea + 1e-9);
    EXPECT_GE(r.reachableWithinArea, r.reachableArea - r.realLeftoverArea - r.gougeArea - 1e-9);
    EXPECT_GE(r.reachableWithinShare, 98.0);
    EXPECT_LT(r.withinShare, 90.0);  // the cap is a ninth of the surface
    EXPECT_TRUE(r.passed);
    const VerifyInput in = readVerifyInput(tmp.path());
    const std::string json = verifyJson(in, fastParams(0.2), r);
    EXPECT_NE(json.find("\"reach_rule\": \"faces\""), std::string::npos);
    EXPECT_NE(json.find("\"real_leftover_area_mm2\""), std::string::npos);

    // The same job declaring the side faces instead: the cap's leftover is a real miss, and
    // the share is over the caps only.
    spec.unreachableFaces = facesLabelled(0);
    writeJobFolder(tmp.path(), spec);
    const VerifyResult wrong = verifyFolder(tmp.path(), fastParams(0.2));
    EXPECT_NEAR(wrong.reachableArea, capArea + otherCap, 1e-9);
    EXPECT_GE(wrong.realLeftoverArea, capArea - rimShare);
    EXPECT_LT(wrong.reachableWithinShare, 55.0);
    EXPECT_FALSE(wrong.passed);

    // Faces of another model (its face count differs, e.g. --model): the area rule, noted.
    spec.unreachableFaces = facesLabelled(2);
    spec.facesOf = jobModel().faceCount() + 1;
    writeJobFolder(tmp.path(), spec);
    const VerifyResult other = verifyFolder(tmp.path(), fastParams(0.2));
    EXPECT_FALSE(other.reachByFaces);
    ASSERT_EQ(other.notes.size(), 1u);
    EXPECT_NE(other.notes[0].find("faces, but the model has"), std::string::npos) << other.notes[0];
}

TEST(Verify, SpindleOffAndFeedZeroAndUnknownCodesAreFindings)
{
    test::TempDir tmp;
    JobSpec spec;
    // Line 5 (S16000 M3) becomes a spindle stop: every cut of the program runs with it off.
    std::string side = sideProgram(8.0);
    side.replace(side.find("S16000 M3"), 9, "M5");
    spec.side = side;
    spec.end = "%\nG21 G90 G94\nT1 M6\nS16000 M3\nG0 X-12 Y-12\nG0 Z2\nG1 Z-1\nG7\nG1 X12 F300\nM30\n";
    writeJobFolder(tmp.path(), spec);
    const VerifyResult r = verifyFolder(tmp.path(), fastParams(0.25));
    EXPECT_FALSE(r.passed);
    EXPECT_GE(count(r, VerifyFinding::Kind::SpindleOff), 16u);
    std::vector<int> errorLines;
    for (const auto& f : r.findings)
        if (f.kind == VerifyFinding::Kind::ProgramError && f.program == "02-end-top.tap") errorLines.push_back(f.line);
    EXPECT_EQ(errorLines, (std::vector<int>{7, 8})) << "G1 without feed on line 7, unknown G7 on line 8";
}

TEST(Verify, ShankAndHolderContact)
{
    test::TempDir tmp;
    JobSpec spec;
    spec.flute = 1.0;     // the side passes cut 2 mm deep: the shank rubs above 1 mm
    spec.stickout = 1.5;  // and the holder sits 1.5 mm above the tip: it meets the stock too
    writeJobFolder(tmp.path(), spec);
    const VerifyResult r = verifyFolder(tmp.path(), fastParams(0.25));
    EXPECT_FALSE(r.passed);
    EXPECT_GT(count(r, VerifyFinding::Kind::CutAboveFlutes), 0u);
    EXPECT_GT(count(r, VerifyFinding::Kind::HolderContact), 0u);
    for (const auto& f : r.findings)
        if (f.kind == VerifyFinding::Kind::CutAboveFlutes || f.kind == VerifyFinding::Kind::HolderContact) {
            EXPECT_EQ(f.program, "01-side-a000.tap");
            EXPECT_GT(f.line, 6);
        }
}

TEST(Verify, TravelAndALimits)
{
    test::TempDir tmp;
    JobSpec spec;
    spec.side = sideProgram(8.0, "G0 Z100");  // the Stepcraft's axis is 65 mm up, Z travel 140 mm
    writeJobFolder(tmp.path(), spec);
    VerifyInput in = readVerifyInput(tmp.path(), {}, test::sourceDir() / "resources");
    core::NullProgress progress;
    VerifyResult r = runVerify(in, fastParams(0.25), progress);
    EXPECT_EQ(count(r, VerifyFinding::Kind::OutsideTravel), 1u);
    EXPECT_EQ(count(r, VerifyFinding::Kind::ALimit), 0u);  // the Stepcraft's A is continuous
    // A machine whose A stops at 270 degrees: the 360 degree turns are outside.
    ASSERT_TRUE(in.machine);
    in.machine->a.continuous = false;
    in.machine->a.minAngle = -90;
    in.machine->a.maxAngle = 270;
    r = runVerify(in, fastParams(0.25), progress);
    EXPECT_EQ(count(r, VerifyFinding::Kind::ALimit), 1u);
    // Without a profile the travel is not checked, and the result says so.
    in.machine.reset();
    r = runVerify(in, fastParams(0.25), progress);
    EXPECT_EQ(count(r, VerifyFinding::Kind::OutsideTravel), 0u);
    ASSERT_EQ(r.notes.size(), 1u);
}

TEST(Verify, BadInputsThrow)
{
    test::TempDir tmp;
    EXPECT_THROW(readVerifyInput(tmp.path()), core::InputError);  // no job.json
    writeJobFolder(tmp.path(), {});
    fs::remove(tmp / "02-end-top.tap");
    EXPECT_THROW(readVerifyInput(tmp.path()), core::InputError);
    writeJobFolder(tmp.path(), {});
    std::ofstream(tmp / "job.json") << "{\"format\": \"fresa-job\", \"stock\": {}}";
    EXPECT_THROW(readVerifyInput(tmp.path()), core::InputError);
    writeJobFolder(tmp.path(), {});
    fs::remove(tmp / "plan" / "segmentation.ply");
    EXPECT_THROW(readVerifyInput(tmp.path()), core::InputError);
    for (const char* ranges : {"5-2", "1,1", "x", "0-99999"}) {  // backwards, repeated, not a number, beyond the faces
        JobSpec bad;
        bad.unreachableFaces = ranges;
        writeJobFolder(tmp.path(), bad);
        try {
            readVerifyInput(tmp.path());
            ADD_FAILURE() << ranges << " was accepted";
        } catch (const core::InputError& e) {
            EXPECT_NE(std::string(e.what()).find("unreachable_faces.ranges"), std::string::npos) << e.what();
        }
    }
    writeJobFolder(tmp.path(), {});
    const VerifyInput in = readVerifyInput(tmp.path());
    VerifyParams p = fastParams();
    p.resolution = 0;
    core::NullProgress progress;
    EXPECT_THROW(runVerify(in, p, progress), core::UsageError);
    progress.requestCancel();
    EXPECT_THROW(runVerify(in, fastParams(), progress), core::Cancelled);
}

TEST(Verify, PngAndRenderer)
{
    Image img;
    img.width = 3;
    img.height = 2;
    img.rgb.assign(18, 200);
    const std::string png = encodePng(img);
    ASSERT_GT(png.size(), 33u);
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    EXPECT_EQ(png.substr(12, 4), "IHDR");
    EXPECT_EQ(static_cast<unsigned char>(png[19]), 3u);  // width, big endian
    EXPECT_EQ(static_cast<unsigned char>(png[23]), 2u);
    img.rgb.pop_back();
    EXPECT_THROW(encodePng(img), core::UsageError);

    // A red cylinder seen from +Z fills the middle, not the corners.
    const core::Mesh m = xCylinder(5, -5, 5, 32, 4);
    std::vector<Eigen::Vector3f> red(m.vertexCount(), Eigen::Vector3f(1, 0, 0));
    const Image r = renderMesh(m, red, core::Vec3(0, 0, 1), core::Vec3(1, 0, 0), core::Vec3::Zero(), 10, 64);
    auto px = [&](int x, int y) { return &r.rgb[(static_cast<std::size_t>(y) * 64 + x) * 3]; };
    EXPECT_GT(px(32, 32)[0], 200);
    EXPECT_LT(px(32, 32)[1], 20);
    EXPECT_EQ(px(1, 1)[0], 250);
    EXPECT_EQ(px(1, 1)[1], 250);
    EXPECT_THROW(renderMesh(m, red, core::Vec3(1, 0, 0), core::Vec3(1, 0, 0), core::Vec3::Zero(), 10, 64),
                 core::UsageError);
}

} // namespace
} // namespace fresa::cam
