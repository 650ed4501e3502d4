// SPDX-License-Identifier: GPL-3.0-or-later
// The grblHAL post: golden file, tool change with and without controller support, 256.
#include "fresa/gcode/post.hpp"

#include "post_test_support.hpp"

#include <gtest/gtest.h>

using namespace fresa::gcode;
using namespace fresa::gcode::posttest;

namespace {

TEST(PostGrblHal, GoldenInverseTime)
{
    PostOptions options;
    options.inverseTime = true;
    options.programName = "synthetic";
    expectGolden("post-grblhal-g93.nc", post(syntheticProgram(true), Dialect::GrblHal, options));
}

TEST(PostGrblHal, WithoutToolChangeSupportItPauses)
{
    const std::string text = post(syntheticProgram(true), Dialect::GrblHal, {});
    EXPECT_EQ(text.find("M6"), std::string::npos) << text;
    EXPECT_NE(text.find("M5\n(MSG, change to tool T2 ball 1 mm 2-flute, D1 mm, set its length, then resume)\nT2 M0\n"),
              std::string::npos)
        << text;
    EXPECT_TRUE(movesOfKind(text, Move::ToolChange).empty());
    EXPECT_EQ(movesOfKind(text, Move::Pause).size(), 3u);
    // Read as a manual change (verification does): the T word's tool goes in at the pause.
    InterpretParams manual;
    manual.manualToolChangeAtPause = true;
    const auto changes = interpret(parse(text, "t.nc"), manual);
    int toolChanges = 0, last = 0;
    for (const auto& m : changes.moves)
        if (m.kind == Move::ToolChange) {
            ++toolChanges;
            last = m.tool;
        }
    EXPECT_EQ(toolChanges, 2);
    EXPECT_EQ(last, 2);
    EXPECT_EQ(text.find(';'), std::string::npos); // comments in parentheses only
}

TEST(PostGrblHal, WithToolChangeSupportItWritesM6)
{
    PostOptions options;
    options.toolChangeSupported = true;
    const std::string text = post(syntheticProgram(true), Dialect::GrblHal, options);
    EXPECT_NE(text.find("M5\n(Tool change: T2 ball 1 mm 2-flute, D1 mm)\nT2 M6\n"), std::string::npos) << text;
    EXPECT_EQ(movesOfKind(text, Move::ToolChange).size(), 2u);
    EXPECT_EQ(movesOfKind(text, Move::Pause).size(), 1u); // only the program's Pause
    EXPECT_LE(longestLine(text), 256u);
}

} // namespace
