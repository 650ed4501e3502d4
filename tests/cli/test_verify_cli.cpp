// SPDX-License-Identifier: GPL-3.0-or-later
// End-to-end tests of `fresa verify`: a synthetic job folder (a turned cylinder and a faced
// end) passes with exit 0 and writes its report; the same job with the side setup's Z
// shifted by -0.5 mm fails with exit 3 as gouging; a rapid through the stock is named with
// its program and line; bad input exits 1.
#include "fresa/core/io.hpp"
#include "fresa/core/mesh.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

namespace {

namespace fs = std::filesystem;
using fresa::test::RunResult;
using fresa::test::TempDir;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }
RunResult run(const std::string& args) { return fresa::test::runFresa(args, 120); }

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// Closed cylinder r 8 about +X over x in [0, 29] (stock frame), with ringed caps.
fresa::core::Mesh model()
{
    constexpr int seg = 64, rings = 30, capRings = 6;
    const double r = 8, pi = std::numbers::pi;
    fresa::core::Mesh m;
    auto ring = [&](double x, double rr) {
        const auto start = static_cast<fresa::core::Index>(m.vertexCount());
        for (int i = 0; i < seg; ++i)
            m.addVertex(fresa::core::Vec3(x, rr * std::cos(2 * pi * i / seg), rr * std::sin(2 * pi * i / seg)));
        return start;
    };
    std::vector<fresa::core::Index> side;
    for (int k = 0; k < rings; ++k) side.push_back(ring(29.0 * k / (rings - 1), r));
    auto band = [&](fresa::core::Index a, fresa::core::Index b, bool flip) {
        for (int i = 0; i < seg; ++i) {
            const auto a0 = a + i, a1 = a + (i + 1) % seg, b0 = b + i, b1 = b + (i + 1) % seg;
            if (flip) {
                m.addTriangle(a0, b1, a1);
                m.addTriangle(a0, b0, b1);
            } else {
                m.addTriangle(a0, a1, b1);
                m.addTriangle(a0, b1, b0);
            }
        }
    };
    for (int k = 0; k + 1 < rings; ++k) band(side[k], side[k + 1], false);
    for (int cap = 0; cap < 2; ++cap) {
        const double x = cap == 0 ? 0.0 : 29.0;
        fresa::core::Index prev = side[cap == 0 ? 0 : rings - 1];
        for (int j = 1; j < capRings; ++j) {
            const auto next = ring(x, r * (capRings - j) / capRings);
            band(prev, next, cap == 0);
            prev = next;
        }
        const auto c = m.addVertex(fresa::core::Vec3(x, 0, 0));
        for (int i = 0; i < seg; ++i) {
            if (cap == 0) m.addTriangle(prev + i, c, prev + (i + 1) % seg);
            else m.addTriangle(prev + i, prev + (i + 1) % seg, c);
        }
    }
    m.faceAttr.label.assign(m.faceCount(), 0);
    return m;
}

std::string sideProgram(double radius, const std::string& extra = "")
{
    std::ostringstream o;
    o << "%\nG21 G90 G94\nT1 M6\nS16000 M3\nG0 Z12\n";
    for (int x = 0; x <= 30; x += 2) {
        o << "G0 X" << x << " Y0 A0\nG1 Z" << radius << " F300\nG1 A360 F3000\nG0 Z12\n";
        if (x == 0) o << extra;
    }
    o << "M5\nM30\n";
    return o.str();
}

std::string endProgram()
{
    std::ostringstream o;
    o << "%\nG21 G90 G94\nT1 M6\nS16000 M3\nG0 X-12 Y-12\nG0 Z2\nG1 Z-1 F300\n";
    bool right = true;
    for (int y = -12; y <= 12; y += 3) {
        o << "G1 Y" << y << "\nG1 X" << (right ? 12 : -12) << "\n";
        right = !right;
    }
    o << "G0 Z10\nM5\nM30\n";
    return o.str();
}

void writeJob(const fs::path& dir, const std::string& side)
{
    fs::create_directories(dir / "plan");
    fresa::core::writeMesh(model(), dir / "plan" / "segmentation.ply");
    std::ofstream(dir / "01-side-a000.nc") << side;
    std::ofstream(dir / "02-end-top.nc") << endProgram();
    std::ofstream(dir / "job.json") << R"({"format": "fresa-job", "version": 1, "machine": "generic-grblhal-4axis",
"plan_dir": "plan", "stock": {"diameter_mm": 20, "length_mm": 30},
"model_to_stock": {"rotation": [[1,0,0],[0,1,0],[0,0,1]], "centre_mm": [0,0,0], "offset_mm": [0,0,0]},
"tools": [{"id": 1, "name": "flat 4", "type": "flat", "diameter_mm": 4, "corner_radius_mm": 0, "flute_length_mm": 5,
           "stickout_mm": 15, "shank_diameter_mm": 4, "holder_diameter_mm": 19, "holder_length_mm": 25}],
"setups": [
 {"index": 1, "name": "side-a000", "file": "01-side-a000.nc", "kind": "side", "a_deg": 0,
  "frame": {"rotation": [[1,0,0],[0,1,0],[0,0,1]], "offset_mm": [0,0,0]}, "unreachable_area_mm2": 0},
 {"index": 2, "name": "end-top", "file": "02-end-top.nc", "kind": "end-first", "a_deg": null,
  "frame": {"rotation": [[0,1,0],[0,0,1],[1,0,0]], "offset_mm": [0,0,-30]}, "unreachable_area_mm2": 0}]}
)";
}

// The model's sharp rims coincide with sharp edges of the machined material, where the
// deviation is known to about one resolution: the gouge limit here is 1.5 resolutions.
const std::string kFast = " --resolution 0.1 --max-gouge 0.15 --chord-tolerance 0.02 --image-size 64 --mesh-cell 0.4";

TEST(CliVerify, GoodJobPassesAndWritesTheReport)
{
    TempDir tmp;
    writeJob(tmp / "job", sideProgram(8));
    const RunResult r = run("verify " + q(tmp / "job") + kFast);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("PASSED"), std::string::npos) << r.output;
    const fs::path out = tmp / "job" / "verify";  // the default report folder
    const std::string json = slurp(out / "verify.json");
    EXPECT_NE(json.find("\"passed\": true"), std::string::npos);
    EXPECT_NE(json.find("\"histogram\""), std::string::npos);
    const std::string html = slurp(out / "report.html");
    for (const char* png : {"part.png", "deviation.png"}) {
        EXPECT_NE(html.find(png), std::string::npos) << png;
        EXPECT_EQ(slurp(out / png).substr(1, 3), "PNG") << png;
    }
    EXPECT_GT(fresa::core::readMesh(out / "simulated.stl").faceCount(), 1000u);
    // Same input, same verify.json.
    const RunResult again = run("verify " + q(tmp / "job") + " -o " + q(tmp / "again") + kFast);
    ASSERT_EQ(again.exitCode, 0) << again.output;
    EXPECT_EQ(slurp(tmp / "again" / "verify.json"), json);
}

TEST(CliVerify, SetupShiftedDownIsAGougeExit3)
{
    TempDir tmp;
    writeJob(tmp / "job", sideProgram(7.5));
    const RunResult r = run("verify " + q(tmp / "job") + " -o " + q(tmp / "out") + kFast);
    EXPECT_EQ(r.exitCode, 3) << r.output;
    EXPECT_NE(r.output.find("FAILED"), std::string::npos) << r.output;
    EXPECT_NE(slurp(tmp / "out" / "report.html").find("FAILED"), std::string::npos);
    EXPECT_NE(slurp(tmp / "out" / "verify.json").find("\"passed\": false"), std::string::npos);
}

TEST(CliVerify, RapidThroughTheStockIsNamedWithItsLine)
{
    TempDir tmp;
    // Lines 1-5 preamble, 6-9 the first pass; line 10 is the rapid into the stock.
    writeJob(tmp / "job", sideProgram(8, "G0 X15 Z5\nG0 Z12\n"));
    const RunResult r = run("verify " + q(tmp / "job") + " -o " + q(tmp / "out") + kFast);
    EXPECT_EQ(r.exitCode, 3) << r.output;
    EXPECT_NE(r.output.find("01-side-a000.nc:10: rapid-through-material"), std::string::npos) << r.output;
    EXPECT_NE(slurp(tmp / "out" / "report.html").find("findings.png"), std::string::npos);
}

TEST(CliVerify, BadInputExits1AndBadFlagExits2)
{
    TempDir tmp;
    RunResult r = run("verify " + q(tmp.path()));
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("job.json"), std::string::npos) << r.output;
    writeJob(tmp / "job", sideProgram(8));
    fs::remove(tmp / "job" / "02-end-top.nc");
    r = run("verify " + q(tmp / "job"));
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("02-end-top.nc"), std::string::npos) << r.output;
    r = run("verify " + q(tmp / "job") + " --resolution -1");
    EXPECT_EQ(r.exitCode, 2) << r.output;
    r = run("verify " + q(tmp / "job") + " --no-such-flag 1");
    EXPECT_EQ(r.exitCode, 2) << r.output;
}

} // namespace
