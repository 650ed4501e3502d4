// SPDX-License-Identifier: GPL-3.0-or-later
// Resume from a line (resume.hpp): the preamble rebuilds the modal state and the position,
// so the resumed run ends where the whole run ends; the cases that cannot be resumed say why.
#include "fresa/machine/resume.hpp"
#include "fresa/machine/sim_grbl.hpp"
#include "fresa/machine/stream_program.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

using namespace fresa;
using namespace fresa::machine;
using namespace std::chrono_literals;

namespace {

// Line numbers matter in these tests: each string is one source line.
std::string join(const std::vector<std::string>& lines)
{
    std::string s;
    for (const auto& l : lines) s += l + "\n";
    return s;
}

// A program that changes every mode the preamble has to rebuild: spindle, A, units (G20),
// incremental distance (G91), plane, feed. Line 13 is inside the inch/incremental part.
const std::vector<std::string> kModal = {
    "(resume test)",          // 1
    "G21 G90 G94 G17",        // 2
    "G0 Z12",                 // 3  clearance
    "S12000 M3",              // 4
    "G0 A90",                 // 5
    "G0 X5 Y5",               // 6
    "G1 Z-1 F600",            // 7
    "G1 X20 Y8 A120",         // 8
    "G20",                    // 9  inches from here
    "G91",                    // 10 incremental from here
    "G1 X0.5 Y-0.2 F40",      // 11 +12.7, -5.08 mm
    "G1 X0.25",               // 12
    "G1 Y0.5 A10",            // 13
    "G1 X-1 Z0.02",           // 14
    "G90 G21",                // 15
    "G0 Z12",                 // 16
    "M5",                     // 17
    "M30",                    // 18
};

/// Streams `lines` into a fresh simulator (which first moves to `startAt`, a position that
/// has nothing to do with the program) and returns the final machine position.
AxisVector runOnSim(const std::vector<StreamLine>& lines, const std::string& startAt = "")
{
    SimGrblConfig c;
    c.speedup = 100.0;
    SimGrbl sim(c);
    GrblStreamer s(sim, {}, [&] { return sim.now(); });
    EXPECT_TRUE(s.awaitWelcome());
    std::vector<StreamLine> job;
    if (!startAt.empty()) job.push_back({cleanGcodeLine(startAt), 0});
    job.insert(job.end(), lines.begin(), lines.end());
    s.startJob(job);
    EXPECT_EQ(s.runToCompletion(600s), StreamState::Finished) << s.stats().message;
    EXPECT_EQ(s.stats().rejected, 0u);
    return sim.position();
}

void expectNear(const AxisVector& a, const AxisVector& b)
{
    ASSERT_EQ(a.count, b.count);
    for (int i = 0; i < a.count; ++i) EXPECT_NEAR(a[i], b[i], 1e-3) << "axis " << i;
}

} // namespace

TEST(Resume, ResumedRunEndsWhereTheWholeRunEnds)
{
    const std::string text = join(kModal);
    const std::vector<StreamLine> whole = prepareProgram(text, "modal.nc");
    // The whole program, minus M30 so the position stays observable (M30 keeps it anyway).
    const AxisVector full = runOnSim(whole);
    for (const std::int64_t from : {7, 11, 13, 14, 16}) {
        SCOPED_TRACE("resume at line " + std::to_string(from));
        const ResumePlan plan = planResume(text, "modal.nc", from);
        EXPECT_EQ(plan.resumeLine, from);
        // Start somewhere else: the preamble must not depend on where the machine is.
        expectNear(runOnSim(plan.lines, "G0 X40 Y-3 Z30 A-45"), full);
    }
}

TEST(Resume, PreambleRestoresThePositionBeforeTheLine)
{
    const std::string text = join(kModal);
    const ResumePlan plan = planResume(text, "modal.nc", 13);
    // Before line 13: X = 20 + 12.7 + 6.35 = 39.05, Y = 8 - 5.08 = 2.92, Z = -1, A = 120.
    EXPECT_NEAR(plan.workPosition.x, 39.05, 1e-9);
    EXPECT_NEAR(plan.workPosition.y, 2.92, 1e-9);
    EXPECT_NEAR(plan.workPosition.z, -1.0, 1e-9);
    EXPECT_NEAR(plan.workPosition.a, 120.0, 1e-9);
    EXPECT_DOUBLE_EQ(plan.safeZ, 12.0); // the program's highest rapid
    // Only the preamble: the machine ends at the resume point.
    const std::vector<StreamLine> pre(plan.lines.begin(), plan.lines.begin() + static_cast<long>(plan.preambleLines));
    const AxisVector at = runOnSim(pre, "G0 X-10 Y10 Z5 A7");
    AxisVector want;
    want.count = 4;
    want[0] = 39.05;
    want[1] = 2.92;
    want[2] = -1.0;
    want[3] = 120.0;
    expectNear(at, want);

    // The preamble: retract first, spindle with its dwell, A before X/Y, plunge, modes back.
    std::vector<std::string> t;
    for (std::size_t i = 0; i < plan.preambleLines; ++i) t.push_back(plan.lines[i].text);
    const std::vector<std::string> expected = {"G21G90G94G17G54", "G0Z12",       "S12000M3", "G4P3", "G0A120",
                                               "G0X39.05Y2.92",   "G1Z-1F300",   "G20",      "G91",  "F40"};
    EXPECT_EQ(t, expected);
    // The preamble completes nothing new; the program's lines keep their numbers.
    for (std::size_t i = 0; i < plan.preambleLines; ++i) EXPECT_EQ(plan.lines[i].sourceLine, 12);
    EXPECT_EQ(plan.lines[plan.preambleLines].sourceLine, 13);
    EXPECT_EQ(plan.lines[plan.preambleLines].text, "G1Y0.5A10");
    EXPECT_EQ(plan.lines.size() - plan.preambleLines, 6u); // lines 13..18
    EXPECT_FALSE(plan.notes.empty());
}

TEST(Resume, CommentLineResumesAtTheNextCommand)
{
    const std::string text = join({"G21 G90", "G0 Z5", "(roughing)", "", "G1 X1 F100", "M30"});
    const ResumePlan plan = planResume(text, "c.nc", 3);
    EXPECT_EQ(plan.resumeLine, 5);
    EXPECT_EQ(plan.lines.back().text, "M30");
    // The program has no A word: the preamble must not send one (a 3-axis GRBL refuses it).
    for (const auto& l : plan.lines) EXPECT_EQ(l.text.find('A'), std::string::npos) << l.text;
    // Spindle off before the line: the preamble says so.
    EXPECT_EQ(plan.lines[2].text, "M5");
}

TEST(Resume, ExplicitSafeHeightAndPlungeFeed)
{
    const std::string text = join({"G21 G90", "G0 Z5", "G1 Z-2 F800", "G1 X10", "G1 X20", "M30"});
    ResumeParams p;
    p.safeZ = 25;
    p.plungeFeed = 120;
    const ResumePlan plan = planResume(text, "p.nc", 5, p);
    EXPECT_DOUBLE_EQ(plan.safeZ, 25.0);
    bool plunge = false;
    for (std::size_t i = 0; i < plan.preambleLines; ++i) plunge = plunge || plan.lines[i].text == "G1Z-2F120";
    EXPECT_TRUE(plunge);
    EXPECT_EQ(plan.lines[1].text, "G0Z25");
}

TEST(Resume, RefusesWhatCannotBeResumed)
{
    const auto failsAt = [](const std::vector<std::string>& lines, std::int64_t from, std::int64_t badLine,
                            const std::string& words) {
        try {
            (void)planResume(join(lines), "bad.nc", from);
            ADD_FAILURE() << "accepted a resume at line " << from;
        } catch (const core::InputError& e) {
            EXPECT_EQ(e.line(), badLine) << e.what();
            EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
        }
    };
    failsAt({"G21", "G0 Z5", "G92 X0", "G1 X1 F10", "M30"}, 4, 3, "G92");
    failsAt({"G21", "G0 Z5", "G53 G0 Z-1", "G1 X1 F10", "G1 X2", "M30"}, 5, 3, "Z at a machine position");
    failsAt({"G21", "G0 Z5", "G28", "G0 X1 Y1", "G1 X2 F10", "M30"}, 5, 3, "at a machine position");
    failsAt({"G21", "G0 Z5", "M30", "G1 X1 F10"}, 4, 3, "ends");
    failsAt({"G21", "G0 Z5", "G1 X1 Q", "G1 X2 F10", "M30"}, 4, 3, "cannot rebuild");
    failsAt({"G21", "G0 Z5", "M30", "", "(end)"}, 4, 4, "last command is on line 3");
    failsAt({"G21 G90", "G1 X1 F10", "G1 X2"}, 3, 0, "no rapid");
    EXPECT_THROW((void)planResume(join({"G0 Z1", "G1 X1 F1"}), "z.nc", 0), core::UsageError);
    ResumeParams p;
    p.plungeFeed = 0;
    EXPECT_THROW((void)planResume(join({"G0 Z1", "G1 X1 F1"}), "z.nc", 2, p), core::UsageError);
}

TEST(Resume, AnAbsoluteMoveAfterG53MakesThePositionKnownAgain)
{
    const std::string text = join({"G21 G90", "G53 G0 Z-1", "G0 X1 Y1 Z5", "G1 Z-1 F100", "G1 X5", "M30"});
    const ResumePlan plan = planResume(text, "g53.nc", 5);
    EXPECT_NEAR(plan.workPosition.x, 1.0, 1e-12);
    EXPECT_NEAR(plan.workPosition.z, -1.0, 1e-12);
}

TEST(StreamProgram, HeaderPauseMessagesAndOtherControllersPrograms)
{
    const std::string text = "%\n(Program: 01-side.nc)\n(Clamp the stock)\nG21\n(MSG, change to tool T1)\nT1 M0\n"
                             "G0 Z5\n(MSG, change to tool T3 ball)\nT3 M0\nM30\n";
    const StreamProgram p = readStreamProgram(text, "p.nc");
    EXPECT_EQ(p.header, (std::vector<std::string>{"(Program: 01-side.nc)", "(Clamp the stock)"}));
    EXPECT_EQ(p.lines.front().text, "G21");
    EXPECT_EQ(pauseMessage(text, 6), "change to tool T1");
    EXPECT_EQ(pauseMessage(text, 9), "change to tool T3 ball");
    EXPECT_EQ(pauseMessage(text, 3), "");
    try {
        (void)readStreamProgram("(Program: a.tap)\n(Fresa G-code for UCCNC, mm and degrees)\nG21\n", "a.tap");
        ADD_FAILURE() << "a UCCNC program was accepted";
    } catch (const core::InputError& e) {
        EXPECT_NE(std::string(e.what()).find("--post grblhal"), std::string::npos) << e.what();
    }
    EXPECT_THROW((void)readStreamProgram("(only comments)\n", "c.nc"), core::InputError);
}
