// SPDX-License-Identifier: GPL-3.0-or-later
// Checks before sending (preflight.hpp): a program that cannot fit the machine is refused
// with the line that shows it; one that fits passes; warnings do not refuse.
#include "fresa/gcode/parser.hpp"
#include "fresa/machine/preflight.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>

using namespace fresa;
using namespace fresa::machine;

namespace {

MachineProfile grblhal() { return loadProfileByName("generic-grblhal-4axis", test::sourceDir() / "resources"); }

PreflightReport check(const std::string& text, const MachineProfile& p, const ControllerFacts& f = {})
{
    return preflight(gcode::interpret(gcode::parse(text, "t.nc"), {}), p, f);
}

bool mentions(const PreflightReport& r, int line, const std::string& words)
{
    for (const auto& f : r.findings)
        if (f.line == line && f.message.find(words) != std::string::npos) return true;
    return false;
}

} // namespace

TEST(Preflight, AProgramThatFitsPasses)
{
    const MachineProfile p = grblhal(); // 600 x 400 x 100 mm, continuous A
    const auto r = check("G21 G90\nG0 Z30\nG0 A90\nG1 X100 Y-20 Z-5 F800\nG1 X-50 A450\nM30\n", p);
    EXPECT_TRUE(r.fits()) << r.refusalText("t.nc");
    EXPECT_TRUE(r.usesA);
    EXPECT_DOUBLE_EQ(r.min.x, -50);
    EXPECT_DOUBLE_EQ(r.max.x, 100);
    EXPECT_DOUBLE_EQ(r.max.a, 450);
}

TEST(Preflight, RefusesAnExtentBeyondTheTravel)
{
    const MachineProfile p = grblhal();
    // Z spans 30 - (-75) = 105 mm > 100 mm; the deepest point is on line 4.
    const auto r = check("G21 G90\nG0 Z30\nG1 Z-5 F300\nG1 Z-75\nG0 Z30\n", p);
    EXPECT_FALSE(r.fits());
    EXPECT_TRUE(mentions(r, 2, "Z spans 105 mm")) << r.refusalText("t.nc");
    EXPECT_NE(r.refusalText("t.nc").find("t.nc:2: Z spans 105 mm (-75 at line 4"), std::string::npos)
        << r.refusalText("t.nc");
}

TEST(Preflight, RefusesALimitedRotaryAxisOutOfRange)
{
    MachineProfile p = grblhal();
    p.a.continuous = false;
    p.a.minAngle = -180;
    p.a.maxAngle = 180;
    const auto r = check("G21 G90\nG0 Z30\nG0 A90\nG1 A270 F1000\nG0 A-200\n", p);
    EXPECT_TRUE(mentions(r, 4, "above the A limit of 180 deg"));
    EXPECT_TRUE(mentions(r, 5, "below the A limit of -180 deg"));
}

TEST(Preflight, RefusesAWordsForAControllerWithoutA)
{
    ControllerFacts f;
    f.axisLetters = "XYZ";
    const auto r = check("G21 G90\nG0 Z30\nG1 X5 F500\nG0 A90\n", grblhal(), f);
    EXPECT_TRUE(mentions(r, 4, "no A axis"));
    f.axisLetters = "XYZA";
    EXPECT_TRUE(check("G21 G90\nG0 Z30\nG1 X5 F500\nG0 A90\n", grblhal(), f).fits());
    // A 3-axis program on a 3-axis controller is fine.
    f.axisLetters = "XYZ";
    EXPECT_TRUE(check("G21 G90\nG0 Z30\nG1 X5 F500\n", grblhal(), f).fits());
}

TEST(Preflight, UsesTheControllersWorkOffsetAndSoftLimitTravel)
{
    ControllerFacts f;
    f.workOffset = AxisVector{};
    f.workOffset->count = 4;
    (*f.workOffset)[0] = -300; // work X 0 at machine X -300
    (*f.workOffset)[1] = -200;
    (*f.workOffset)[2] = -60;  // work Z 0 at machine Z -60
    std::vector<GrblMessage> settings{parseGrblLine("$20=0"), parseGrblLine("$130=600.000"),
                                      parseGrblLine("$131=400.000"), parseGrblLine("$132=100.000"),
                                      parseGrblLine("$110=4000.000")};
    readTravelSettings(settings, f);
    EXPECT_FALSE(f.softLimits);
    // Without soft limits the machine position counts from power-on: nothing to check.
    EXPECT_TRUE(check("G21 G90\nG0 Z30\nG1 Z-50 F300\nG0 Z30\n", grblhal(), f).fits());
    settings.front() = parseGrblLine("$20=1");
    readTravelSettings(settings, f);
    EXPECT_TRUE(f.softLimits);
    ASSERT_TRUE(f.maxTravel[2].has_value());
    EXPECT_DOUBLE_EQ(*f.maxTravel[2], 100.0);
    // Z +30 in work coordinates is machine -30: inside. Z -50 is machine -110: beyond $132.
    const auto r = check("G21 G90\nG0 Z30\nG1 Z-50 F300\nG0 Z30\n", grblhal(), f);
    EXPECT_TRUE(mentions(r, 3, "machine position -110 mm, beyond the controller's travel of 100 mm ($132)"))
        << r.refusalText("t.nc");
    // Z +70 is machine +10: past the home end.
    EXPECT_TRUE(mentions(check("G21 G90\nG0 Z70\n", grblhal(), f), 2, "beyond the home end"));
    EXPECT_TRUE(check("G21 G90\nG0 Z30\nG1 X200 Y150 Z-20 F300\n", grblhal(), f).fits());
}

TEST(Preflight, WarningsDoNotRefuseAndErrorsDo)
{
    const auto r = check("G21 G90\nG0 Z10\nS30000 M3\nG1 X100 F9000\n", grblhal());
    EXPECT_TRUE(r.fits());
    EXPECT_TRUE(mentions(r, 3, "outside"));
    EXPECT_TRUE(mentions(r, 4, "above an axis' maximum feed"));
    const auto bad = check("G21 G90\nG1 X10\n", grblhal()); // G1 without a feed
    EXPECT_FALSE(bad.fits());
    EXPECT_EQ(bad.findings.front().line, 2);
}
