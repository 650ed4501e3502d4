// SPDX-License-Identifier: GPL-3.0-or-later
// The whole job (cam/job.hpp) on a synthetic part with known answers: a box on the Z axis
// with one chart per face. The programs are read back through the interpreter and checked
// move by move: travel, A only at the clearance, no rapid through the stock, feeds within
// the machine's limits, no cutter position inside the part.
#include "fresa/cam/job.hpp"
#include "fresa/cam/visibility.hpp"
#include "fresa/core/error.hpp"
#include "fresa/gcode/interpreter.hpp"
#include "fresa/gcode/parser.hpp"

#include "test_shapes.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fresa::cam {
namespace {

using core::Vec3;

constexpr double kHalfX = 6, kHalfY = 5, kHalfZ = 10;  // the box, model frame, mm

// A box with six charts: +Z top, -Z bottom, the four sides (travel = -normal).
JobPlan boxPlan()
{
    JobPlan p;
    p.model = test::boxMesh(Vec3(-kHalfX, -kHalfY, -kHalfZ), Vec3(kHalfX, kHalfY, kHalfZ));
    p.axis = Vec3::UnitZ();
    p.stock = {26.0, 30.0};
    p.source = "box";
    p.sourceSha256 = "0";
    const Vec3 normals[] = {Vec3::UnitZ(), -Vec3::UnitZ(), Vec3::UnitX(), -Vec3::UnitX(), Vec3::UnitY(), -Vec3::UnitY()};
    for (int c = 0; c < 6; ++c) {
        JobPlan::ChartInfo info;
        info.id = c;
        info.kind = c == 0 ? JobPlan::ChartInfo::Kind::Top : c == 1 ? JobPlan::ChartInfo::Kind::Bottom : JobPlan::ChartInfo::Kind::Side;
        info.travel = -normals[c];
        p.charts.push_back(info);
    }
    for (std::size_t f = 0; f < p.model.faceCount(); ++f) {
        const Vec3 n = p.model.faceVectorArea(f).normalized();
        int best = 0;
        for (int c = 1; c < 6; ++c)
            if (n.dot(normals[c]) > n.dot(normals[best])) best = c;
        p.faceChart.push_back(best);
        p.charts[static_cast<std::size_t>(best)].area += p.model.faceVectorArea(f).norm();
    }
    return p;
}

JobParams fastParams()
{
    JobParams j;
    j.gridCell = 0.5;
    j.restResolution = 0.5;
    j.finishing.scallop = 0.05;
    j.finishing.sampleStep = 0.2;
    return j;
}

struct Fixture {
    machine::MachineProfile machine;
    machine::ToolLibrary tools;
    Fixture()
    {
        const auto res = test::sourceDir() / "resources";
        machine = machine::loadProfile(res / "machines" / "stepcraft-2840-4th-axis.json");
        tools = machine::loadToolLibrary(res / "tools" / "tools.json");
    }
};

const Job& boxJob()
{
    static const Job job = [] {
        Fixture f;
        core::NullProgress np;
        return runJob(boxPlan(), fastParams(), f.machine, f.tools, np);
    }();
    return job;
}

/// Signed distance to the box (model frame): < 0 inside.
double boxDistance(const Vec3& p)
{
    const Vec3 q = p.cwiseAbs() - Vec3(kHalfX, kHalfY, kHalfZ);
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

/// Work coordinates of setup `s` -> model frame of boxPlan (axis Z, centre 0).
Vec3 toModel(const Setup& s, const Vec3& work, double stockLength)
{
    const Vec3 ps = s.frame.inverse(work);
    const Vec3 a = Vec3::UnitZ(), u = referencePerpendicular(a);
    Eigen::Matrix3d R;
    R.row(0) = a.transpose();
    R.row(1) = u.transpose();
    R.row(2) = a.cross(u).transpose();
    return R.transpose() * (ps - Vec3(stockLength / 2, 0, 0));
}

std::vector<gcode::Move> readBack(const gcode::Program& program, gcode::Dialect dialect = gcode::Dialect::LinuxCnc)
{
    const std::string text = gcode::post(program, dialect, {});
    const auto parsed = gcode::parse(text, "job");
    EXPECT_TRUE(parsed.errors.empty());
    auto result = gcode::interpret(parsed, {});
    EXPECT_TRUE(result.errors.empty());
    return result.moves;
}

TEST(Job, BoxHasFourSidesAndTwoEnds)
{
    const Job& job = boxJob();
    ASSERT_EQ(job.setups.size(), 7u);
    std::vector<double> angles;
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(job.setups[i].kind, Setup::Kind::Side);
        angles.push_back(job.setups[i].aDeg);
        ASSERT_EQ(job.setups[i].charts.size(), 1u);
        // The chart's elevation (its face normal) must point to +Z of the work frame.
        const int c = job.setups[i].charts[0];
        const Vec3 n = -boxPlan().charts[static_cast<std::size_t>(c)].travel;
        const Vec3 a = Vec3::UnitZ(), u = referencePerpendicular(a);
        Eigen::Matrix3d R;
        R.row(0) = a.transpose();
        R.row(1) = u.transpose();
        R.row(2) = a.cross(u).transpose();
        const Vec3 w = job.setups[i].frame.rotation * (R * n);
        EXPECT_NEAR(w.z(), 1.0, 1e-9) << job.setups[i].name;
    }
    std::sort(angles.begin(), angles.end());
    for (std::size_t i = 1; i < angles.size(); ++i) EXPECT_NEAR(angles[i] - angles[i - 1], 90.0, 1e-6);
    EXPECT_EQ(job.setups[4].kind, Setup::Kind::EndFirst);
    EXPECT_EQ(job.setups[4].name, "end-bottom");  // bottomFirst by default
    EXPECT_EQ(job.setups[5].kind, Setup::Kind::Mold);  // the mold holds the bottom for the top
    EXPECT_EQ(job.setups[6].name, "end-top");
    for (const auto& s : job.setups) {
        ASSERT_EQ(s.operations.size(), 2u) << s.name;
        EXPECT_FALSE(s.operations[0].path.empty()) << s.name << " has no roughing";
        EXPECT_FALSE(s.operations[1].path.empty()) << s.name << " has no finishing";
        EXPECT_GT(s.estimatedSeconds, 0.0);
        EXPECT_EQ(s.program.header.estimatedSeconds, s.estimatedSeconds);
    }
}

TEST(Job, ProgramsReadBackSafely)
{
    Fixture f;
    const Job& job = boxJob();
    const JobParams p = fastParams();
    const double Rs = boxPlan().stock.diameter / 2, L = boxPlan().stock.length;
    const double clearZ = Rs + p.clearance;
    const double maxFeed = std::min(f.machine.x.maxFeed, f.machine.y.maxFeed);
    for (const auto& s : job.setups) {
        if (s.kind == Setup::Kind::Mold) continue;  // cut in its own block (Job.MoldPocketIsTheBottomFace)
        const bool side = s.kind == Setup::Kind::Side;
        const double safe = side ? clearZ : p.clearance;
        const auto moves = readBack(s.program);
        ASSERT_FALSE(moves.empty());
        int tool = 0;
        for (const auto& m : moves) {
            if (m.kind == gcode::Move::ToolChange) tool = m.tool;
            if (m.kind != gcode::Move::Rapid && m.kind != gcode::Move::Feed && m.kind != gcode::Move::ArcFeed) continue;
            const Vec3 a(m.start.x, m.start.y, m.start.z), b(m.end.x, m.end.y, m.end.z);
            // Travel: inside the stock's reach, never above the clearance.
            EXPECT_LE(b.z(), safe + 1e-6) << s.name << " line " << m.line;
            if (side) {
                EXPECT_GE(b.x(), -3.0) << s.name << " line " << m.line;
                EXPECT_LE(b.x(), L + 3.0) << s.name << " line " << m.line;
                // A turns only at the clearance.
                if (m.start.a != m.end.a) {
                    EXPECT_GE(std::min(a.z(), b.z()), clearZ - 1e-6) << s.name << " line " << m.line;
                }
            } else {
                EXPECT_EQ(m.start.a, m.end.a) << s.name << " line " << m.line;
            }
            if (m.kind == gcode::Move::Rapid) {
                // No rapid below the clearance inside the stock envelope (sides), below the
                // end face (ends) unless it is vertical.
                const bool horizontal = std::hypot(b.x() - a.x(), b.y() - a.y()) > 1e-9;
                if (horizontal && std::min(a.z(), b.z()) < safe - 1e-6) {
                    for (int k = 0; k <= 20; ++k) {
                        const Vec3 q = a + (b - a) * (k / 20.0);
                        if (side) {
                            EXPECT_GE(std::hypot(q.y(), q.z()), Rs - 1e-6) << s.name << " rapid in the stock, line " << m.line;
                        } else {
                            EXPECT_GE(q.z(), 0.0) << s.name << " rapid below the end face, line " << m.line;
                        }
                    }
                }
                continue;
            }
            EXPECT_GT(m.feed, 0.0);
            EXPECT_LE(m.feed, maxFeed + 1e-9) << s.name << " line " << m.line;
            // No gouge: the ball (T3) centre stays a radius away from the part, the flat
            // (T1) never has its tip or rim inside the part (the allowance is 0.3 mm).
            for (int k = 0; k <= 4; ++k) {
                const Vec3 tip = a + (b - a) * (k / 4.0);
                if (tool == 3) {
                    const Vec3 c = toModel(s, tip + Vec3(0, 0, 0.5), L);
                    EXPECT_GE(boxDistance(c), 0.5 - 2e-3) << s.name << " ball gouges, line " << m.line;
                } else if (tool == 1) {
                    for (int r = 0; r < 16; ++r) {
                        const double t = 2 * M_PI * r / 16;
                        const Vec3 rim = tip + Vec3(1.5 * std::cos(t), 1.5 * std::sin(t), 0);
                        EXPECT_GE(boxDistance(toModel(s, rim, L)), -1e-6) << s.name << " flat gouges, line " << m.line;
                    }
                }
            }
        }
    }
}

TEST(Job, FinishingReachesTheFaces)
{
    // On the flat side faces the ball's tip passes on the face (z = face height) somewhere.
    const Job& job = boxJob();
    for (std::size_t i = 0; i < 4; ++i) {
        const auto& s = job.setups[i];
        const auto& fin = s.operations[1].path;
        double zmin = 1e9, zmax = -1e9;
        for (const auto& m : fin.moves)
            if (m.kind == MoveKind::Cut) {
                zmin = std::min(zmin, m.to.z());
                zmax = std::max(zmax, m.to.z());
            }
        // Face heights in the work frame are the box's half sizes (5 or 6 mm); most cuts run
        // on the face, and over its edges the raster goes no deeper than the wall depth.
        const double face = s.charts[0] <= 3 ? kHalfX : kHalfY;  // charts 2, 3: +-X; 4, 5: +-Y
        (void)zmax;
        // The passes on the face cover it: every point of its interior (away from the edges
        // and from the clamped slabs) is within half a stepover of a cut at the face height.
        const double halfWidth = s.charts[0] <= 3 ? kHalfY : kHalfX;
        const double stepover = s.operations[1].stepover;
        std::vector<std::pair<Vec3, Vec3>> onFace;
        for (std::size_t k = 1; k < fin.moves.size(); ++k)
            if (fin.moves[k].kind == MoveKind::Cut && std::abs(fin.moves[k].to.z() - face) < 1e-6 &&
                std::abs(fin.moves[k - 1].to.z() - face) < 1e-6)
                onFace.emplace_back(fin.moves[k - 1].to, fin.moves[k].to);
        int uncovered = 0, samples = 0;
        for (double x = 9; x <= 21; x += 0.5)
            for (double y = -halfWidth + 1; y <= halfWidth - 1; y += 0.37) {
                ++samples;
                double best = 1e9;
                for (const auto& [a, b] : onFace) {
                    const Eigen::Vector2d d = (b - a).head<2>(), w = Eigen::Vector2d(x, y) - a.head<2>();
                    const double t = d.squaredNorm() > 0 ? std::clamp(w.dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
                    best = std::min(best, (w - t * d).norm());
                }
                uncovered += best > stepover / 2 + 1e-3;
            }
        EXPECT_EQ(uncovered, 0) << s.name << ": " << uncovered << " of " << samples << " face points away from any pass";
        EXPECT_GE(zmin, face - std::max(fastParams().overlap, fastParams().gridCell) - 1e-6) << s.name;
        EXPECT_EQ(s.unreachableArea, 0.0) << s.name;
    }
}

TEST(Job, MoldPocketIsTheBottomFace)
{
    // The part stands on its bottom face (12 x 10 mm) in the pocket: a rectangle grown by
    // the seat clearance, moldDepth deep less the clearance, flat-bottomed.
    const cam::Setup& m = boxJob().setups[5];
    ASSERT_EQ(m.kind, Setup::Kind::Mold);
    const JobParams p = fastParams();
    const double clearance = p.radialAllowance + 0.1, floor = -m.moldDepth + clearance;
    const Vec3 u = referencePerpendicular(Vec3::UnitZ());
    const double hx = std::abs(u.x()) > 0.5 ? kHalfX : kHalfY, hy = std::abs(u.x()) > 0.5 ? kHalfY : kHalfX;
    const double cell = p.gridCell;
    double finMin = 1e9;
    for (const auto& m2 : m.operations[1].path.moves)
        if (m2.kind == MoveKind::Cut) finMin = std::min(finMin, m2.to.z());
    EXPECT_NEAR(finMin, floor, 1e-6) << "the finishing reaches the pocket floor";
    const double R = m.operations[0].tool.diameter / 2;
    for (const auto& mv : m.operations[0].path.moves) {
        if (mv.kind == MoveKind::Rapid || mv.to.z() > -0.01) continue;
        EXPECT_GE(mv.to.z(), floor - 1e-6);
        // The flat's edge stays in the pocket (to within the 0.5 mm grid).
        EXPECT_LE(std::abs(mv.to.x()) + R, hx + clearance + cell + 1e-6) << mv.to.transpose();
        EXPECT_LE(std::abs(mv.to.y()) + R, hy + clearance + cell + 1e-6) << mv.to.transpose();
    }
    EXPECT_GE(m.moldDepth, 3.0);
    EXPECT_NE(m.program.header.zero.find("block"), std::string::npos);
}

TEST(Job, Deterministic)
{
    Fixture f;
    core::NullProgress np;
    const Job again = runJob(boxPlan(), fastParams(), f.machine, f.tools, np);
    const Job& job = boxJob();
    ASSERT_EQ(again.setups.size(), job.setups.size());
    for (std::size_t i = 0; i < job.setups.size(); ++i)
        EXPECT_EQ(gcode::post(again.setups[i].program, gcode::Dialect::Uccnc),
                  gcode::post(job.setups[i].program, gcode::Dialect::Uccnc));
}

TEST(Job, WritesTheFolder)
{
    Fixture f;
    test::TempDir tmp;
    const auto dir = tmp / "job";
    std::filesystem::create_directories(dir);
    std::ofstream(dir / "09-stale.tap") << "old";
    writeJob(boxJob(), boxPlan(), fastParams(), gcode::Dialect::Uccnc, f.machine, dir);
    EXPECT_TRUE(std::filesystem::exists(dir / ("01-" + boxJob().setups[0].name + ".tap")));
    EXPECT_TRUE(std::filesystem::exists(dir / "06-mold.tap"));
    EXPECT_TRUE(std::filesystem::exists(dir / "07-end-top.tap"));
    EXPECT_TRUE(std::filesystem::exists(dir / "job.json"));
    EXPECT_TRUE(std::filesystem::exists(dir / "setup-sheet.html"));
    EXPECT_FALSE(std::filesystem::exists(dir / "09-stale.tap"));
    std::ifstream in(dir / "job.json");
    std::stringstream ss;
    ss << in.rdbuf();
    EXPECT_NE(ss.str().find("\"format\": \"fresa-job\""), std::string::npos);
    EXPECT_NE(ss.str().find("\"estimated_seconds\""), std::string::npos);
    // GRBL 1.1 has no A axis: refused before anything is written.
    const auto grblDir = tmp / "grbl";
    EXPECT_THROW(writeJob(boxJob(), boxPlan(), fastParams(), gcode::Dialect::Grbl, f.machine, grblDir), core::InputError);
    EXPECT_FALSE(std::filesystem::exists(grblDir / "job.json"));
}

TEST(Job, BadInput)
{
    Fixture f;
    core::NullProgress np;
    {   // A stock whose radius is above the rotary axis height hits the table.
        JobPlan p = boxPlan();
        p.stock = {2 * f.machine.a.centreHeight + 2, 30};
        EXPECT_THROW(runJob(p, fastParams(), f.machine, f.tools, np), core::InputError);
    }
    {   // A tool that is not in the library.
        JobParams j = fastParams();
        j.finishingTool = 99;
        EXPECT_THROW(runJob(boxPlan(), j, f.machine, f.tools, np), core::InputError);
    }
    {   // A plan whose model does not fit its stock (another model's plan).
        JobPlan p = boxPlan();
        p.stock.length = 12;
        EXPECT_THROW(runJob(p, fastParams(), f.machine, f.tools, np), core::InputError);
    }
    {   // A tool longer than the machine's Z.
        machine::ToolLibrary t = f.tools;
        for (auto& tool : t.tools) tool.overallLength = 200, tool.stickout = 150;
        EXPECT_THROW(runJob(boxPlan(), fastParams(), f.machine, t, np), core::InputError);
    }
    {   // Labels that do not match the model.
        JobPlan p = boxPlan();
        p.faceChart.pop_back();
        EXPECT_THROW(runJob(p, fastParams(), f.machine, f.tools, np), core::InputError);
    }
}

TEST(Job, FeedsAboveTheMachineAreClampedWithAWarning)
{
    Fixture f;
    core::NullProgress np;
    machine::MachineProfile slow = f.machine;
    slow.x.maxFeed = slow.y.maxFeed = 100;
    const Job job = runJob(boxPlan(), fastParams(), slow, f.tools, np);
    bool warned = false;
    for (const auto& w : job.warnings) warned = warned || w.find("clamped") != std::string::npos;
    EXPECT_TRUE(warned);
    for (const auto& s : job.setups)
        for (const auto& op : s.operations) EXPECT_LE(op.feed, 100.0);
}

double faceArea(const core::Mesh& m, std::uint32_t f) { return 0.5 * m.faceVectorArea(f).norm(); }  // Newell: twice

TEST(Job, UnreachableFacesAreTheFacesNoFinishingTouches)
{
    // The whole box job reaches every face: the list is empty, like the area.
    const JobPlan plan = boxPlan();
    const Job& all = boxJob();
    double sum = 0;
    for (auto f : all.unreachableFaces) sum += faceArea(plan.model, f);
    EXPECT_NEAR(sum, all.unreachableArea, 1e-9);
    // Without the end setups, the top (+Z) and bottom (-Z) faces are reached by no setup:
    // exactly those two, 2 x 12 x 10 mm^2, and job.json lists them for fresa verify.
    Fixture f;
    JobParams p = fastParams();
    p.endSetups = false;
    core::NullProgress np;
    const Job sides = runJob(plan, p, f.machine, f.tools, np);
    std::vector<std::uint32_t> ends;
    for (std::size_t k = 0; k < plan.model.faceCount(); ++k)
        if (plan.faceChart[k] <= 1) ends.push_back(static_cast<std::uint32_t>(k));
    ASSERT_EQ(ends.size(), 2u);
    EXPECT_EQ(sides.unreachableFaces, ends);
    EXPECT_NEAR(sides.unreachableArea, 2 * (2 * kHalfX) * (2 * kHalfY), 1e-9);
    const std::string json = jobJson(sides, plan, p, gcode::Dialect::Uccnc, {});
    EXPECT_NE(json.find("\"unreachable_faces\": {\n    \"face_count\": 6,\n    \"ranges\": \"4-5\"\n  }"), std::string::npos)
        << json.substr(json.find("\"unreachable_faces\""), 120);
}

TEST(Job, FaceRangesRoundTrip)
{
    EXPECT_EQ(formatFaceRanges({}), "");
    EXPECT_EQ(formatFaceRanges({7}), "7");
    const std::vector<std::uint32_t> faces{0, 1, 2, 5, 9, 10, 4000000000u};
    EXPECT_EQ(formatFaceRanges(faces), "0-2,5,9-10,4000000000");
    EXPECT_EQ(parseFaceRanges("0-2,5,9-10,4000000000", 4000000001u), faces);
    EXPECT_EQ(parseFaceRanges("", 0), std::vector<std::uint32_t>{});
    std::string error;
    EXPECT_FALSE(parseFaceRanges("0-2,5", 5, &error));  // face 5 of 5
    EXPECT_NE(error.find("beyond"), std::string::npos) << error;
    EXPECT_FALSE(parseFaceRanges("3-1", 10, &error));
    EXPECT_FALSE(parseFaceRanges("1,1", 10, &error));   // not ascending
    EXPECT_FALSE(parseFaceRanges("1-3,2", 10, &error)); // overlapping
    EXPECT_FALSE(parseFaceRanges("1,", 10, &error));
    EXPECT_FALSE(parseFaceRanges("a", 10, &error));
    EXPECT_FALSE(parseFaceRanges("1 2", 10, &error));
    EXPECT_FALSE(parseFaceRanges("99999999999999999999", 10, &error));
}

} // namespace
} // namespace fresa::cam

namespace fresa::cam {
namespace {

TEST(Job, RotaryFinishingSpiralsOverTheSidesWithInverseTimeFeeds)
{
    Fixture f;
    JobParams p = fastParams();
    p.rotaryFinishing = true;
    p.rotary.scallop = 0.05;
    core::NullProgress np;
    const JobPlan plan = boxPlan();
    const Job job = runJob(plan, p, f.machine, f.tools, np);
    const double L = plan.stock.length, Rs = plan.stock.diameter / 2;
    // Four side setups that only rough, the rotary setup, then the ends and the mold.
    ASSERT_EQ(job.setups.size(), 8u);
    for (int i = 0; i < 4; ++i) {
        EXPECT_EQ(job.setups[static_cast<std::size_t>(i)].operations.size(), 1u);
        EXPECT_EQ(job.setups[static_cast<std::size_t>(i)].operations[0].tool.id, p.roughingTool);
    }
    const auto& r = job.setups[4];
    ASSERT_TRUE(r.rotary);
    EXPECT_EQ(r.kind, fresa::cam::Setup::Kind::Side);
    EXPECT_EQ(r.name, "rotary");
    ASSERT_EQ(r.operations.size(), 1u);
    const Operation& op = r.operations[0];
    // The box's side faces are reached, but for strips a ball radius wide at the ends.
    const double sideArea = 2 * (2 * kHalfX + 2 * kHalfY) * 2 * kHalfZ;
    EXPECT_LT(r.unreachableArea, 0.1 * sideArea);

    // Read back: G93 moves turning A one way, the surface feed as planned, no gouge.
    const std::string text = gcode::post(r.program, gcode::Dialect::LinuxCnc, postOptionsFor(f.machine, gcode::Dialect::LinuxCnc));
    EXPECT_NE(text.find("G93"), std::string::npos);
    const auto parsed = gcode::parse(text, "rotary");
    ASSERT_TRUE(parsed.errors.empty());
    const auto result = gcode::interpret(parsed, {});
    ASSERT_TRUE(result.errors.empty());
    const Vec3 a = Vec3::UnitZ(), u = referencePerpendicular(a);
    Eigen::Matrix3d R;
    R.row(0) = a.transpose();
    R.row(1) = u.transpose();
    R.row(2) = a.cross(u).transpose();
    const auto rotX = [](double deg) {
        return Eigen::AngleAxisd(deg * M_PI / 180, Vec3::UnitX()).toRotationMatrix();
    };
    int turning = 0;
    double lastA = -1e9;
    for (const auto& m : result.moves) {
        if (m.kind != gcode::Move::Feed || m.start.a == m.end.a) continue;
        ++turning;
        EXPECT_TRUE(m.inverseTime) << "line " << m.line;
        EXPECT_GT(m.end.a, m.start.a) << "line " << m.line;
        EXPECT_GE(m.end.a, lastA);
        lastA = m.end.a;
        // Surface feed: the tip's chord in the stock frame over the move's duration.
        const Vec3 p0 = rotX(-m.start.a) * Vec3(m.start.x, m.start.y, m.start.z);
        const Vec3 p1 = rotX(-m.end.a) * Vec3(m.end.x, m.end.y, m.end.z);
        // (Positions are written to 0.001 mm: short moves read back a little off.)
        if ((p1 - p0).norm() > 0.2) {
            EXPECT_NEAR((p1 - p0).norm() * m.inverseTimeFeed, op.feed, 0.01 * op.feed) << "line " << m.line;
        }
        // The ball's centre stays a radius off the box all along the helix.
        for (int k = 0; k <= 4; ++k) {
            const double t = k / 4.0, aa = m.start.a + t * (m.end.a - m.start.a);
            const Vec3 tip(m.start.x + t * (m.end.x - m.start.x), 0.0, m.start.z + t * (m.end.z - m.start.z));
            const Vec3 c = R.transpose() * (rotX(-aa) * (tip + Vec3(0, 0, 0.5)) - Vec3(L / 2, 0, 0));
            EXPECT_GE(boxDistance(c), 0.5 - 2e-3) << "ball gouges at line " << m.line;
            EXPECT_LE(tip.z(), Rs + p.clearance + 1e-6);
        }
    }
    EXPECT_GT(turning, 100);
    EXPECT_GT(lastA, 360.0 * 10); // many turns, one way
}

} // namespace
} // namespace fresa::cam

namespace fresa::cam {
namespace {

// Byte comparison with tests/cam/golden/<name>; FRESA_UPDATE_GOLDEN=1 rewrites it instead.
void expectGoldenJobFile(const std::filesystem::path& name, const std::string& text)
{
    const std::filesystem::path file = test::sourceDir() / "tests" / "cam" / "golden" / name;
    const char* update = std::getenv("FRESA_UPDATE_GOLDEN");
    if (update && std::string(update) == "1") {
        std::filesystem::create_directories(file.parent_path());
        std::ofstream(file, std::ios::binary) << text;
        return;
    }
    ASSERT_TRUE(std::filesystem::exists(file)) << file << " is missing: run with FRESA_UPDATE_GOLDEN=1";
    std::ifstream in(file, std::ios::binary);
    const std::string expected((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (expected == text) return;
    std::size_t at = 0;
    while (at < expected.size() && at < text.size() && expected[at] == text[at]) ++at;
    ADD_FAILURE() << name << " differs from the golden file at line "
                  << std::count(text.begin(), text.begin() + static_cast<long>(at), '\n') + 1
                  << " (rerun with FRESA_UPDATE_GOLDEN=1 when the change is intended)";
}

TEST(Job, GoldenProgramsOfTheBoxInEveryDialect)
{
    // The whole job of the box, coarse so the files stay small, in every dialect: any change
    // to planning, toolpaths or posts shows here byte for byte.
    Fixture f;
    JobParams p;
    p.gridCell = 0.75;
    p.restResolution = 0.75;
    p.finishing.scallop = 0.3;
    p.finishing.sampleStep = 0.5;
    p.roughing.stepdown = 3.0;
    p.libraryCutting = false;
    core::NullProgress np;
    const Job job = runJob(boxPlan(), p, f.machine, f.tools, np);
    ASSERT_FALSE(job.setups.empty());
    const std::pair<gcode::Dialect, const char*> dialects[] = {
        {gcode::Dialect::Uccnc, "tap"}, {gcode::Dialect::GrblHal, "nc"}, {gcode::Dialect::Grbl, "nc"},
        {gcode::Dialect::LinuxCnc, "ngc"}};
    std::size_t bytes = 0;
    for (const auto& [dialect, ext] : dialects) {
        gcode::PostOptions o = postOptionsFor(f.machine, dialect);
        for (std::size_t i = 0; i < job.setups.size(); ++i) {
            const auto& s = job.setups[i];
            if (dialect == gcode::Dialect::Grbl && s.kind == fresa::cam::Setup::Kind::Side) continue; // 3 axes
            char stem[64];
            std::snprintf(stem, sizeof stem, "%02zu-%s.%s", i + 1, s.name.c_str(), ext);
            o.programName = stem;
            const std::string text = gcode::post(s.program, dialect, o);
            bytes += text.size();
            expectGoldenJobFile(std::filesystem::path("box-" + std::string(gcode::dialectName(dialect))) / stem, text);
        }
    }
    EXPECT_LT(bytes, 3u << 20); // keep the golden files small
}

} // namespace
} // namespace fresa::cam
