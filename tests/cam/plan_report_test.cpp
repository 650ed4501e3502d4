// SPDX-License-Identifier: GPL-3.0-or-later
// The plan's report.html: its pictures (sizes from the PNG headers), one table row per chart
// and per setup with links to the setup meshes, the same bytes twice, and a refused size.
#include "fresa/cam/plan_report.hpp"

#include "fresa/core/demo_model.hpp"
#include "fresa/core/error.hpp"

#include "test_shapes.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

namespace fresa::cam {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p)
{
    std::ifstream f(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

/// Width and height from a PNG's IHDR chunk (big-endian at bytes 16 and 20).
std::pair<int, int> pngSize(const std::string& png)
{
    EXPECT_GE(png.size(), 24u);
    EXPECT_EQ(png.substr(1, 3), "PNG");
    const auto be = [&](std::size_t at) {
        return (static_cast<unsigned char>(png[at]) << 24) | (static_cast<unsigned char>(png[at + 1]) << 16) |
               (static_cast<unsigned char>(png[at + 2]) << 8) | static_cast<unsigned char>(png[at + 3]);
    };
    return {static_cast<int>(be(16)), static_cast<int>(be(20))};
}

std::size_t occurrences(const std::string& text, const std::string& needle)
{
    std::size_t n = 0;
    for (auto at = text.find(needle); at != std::string::npos; at = text.find(needle, at + needle.size())) ++n;
    return n;
}

struct Fixture {
    PlanParams params;
    Plan plan;
    std::vector<PlanReportSetup> setups;
};

const Fixture& fixture()
{
    static const Fixture f = [] {
        Fixture x;
        core::DemoFigurineParams demo;
        demo.segments = 24;
        demo.rings = 30;
        x.params.prepare.taubinIterations = 10;
        x.params.axis.candidates = 100;
        x.params.visibility.sideDirections = 12;
        core::NullProgress progress;
        x.plan = runPlan(core::makeDemoFigurine(demo), x.params, progress);
        PlanReportSetup side;
        side.name = "side-a090";
        side.aDeg = 90;
        side.charts = {2, 5};
        side.stock = test::boxMesh(core::Vec3(0, -20, -20), core::Vec3(80, 20, 20));
        side.target = test::boxMesh(core::Vec3(0, -20, -20), core::Vec3(80, 20, 5));
        side.stockVolume = 80 * 40 * 40;
        side.targetVolume = 80 * 40 * 25;
        side.stockFile = "setups/01-side-a090/stock.stl";
        side.targetFile = "setups/01-side-a090/target.stl";
        PlanReportSetup end;  // a setup whose target is missing still gets its stock views
        end.name = "end-bottom";
        end.stock = side.target;
        x.setups = {side, end};
        return x;
    }();
    return f;
}

TEST(PlanReport, PicturesTablesAndLinks)
{
    const Fixture& f = fixture();
    ASSERT_GE(f.plan.segmentation.charts.size(), 3u);
    test::TempDir tmp;
    PlanReportOptions options;
    options.imageSize = 64;
    writePlanReport(f.plan, f.params, PlanSource{"figurine.stl", "abc123"}, f.setups, tmp / "p", options);
    // Four views round the axis; the segmentation adds the two ends; a setup shows stock and
    // target, each from the tool's side and obliquely, at three quarters of the size.
    EXPECT_EQ(pngSize(slurp(tmp / "p" / "saliency.png")), std::make_pair(4 * 64, 64));
    EXPECT_EQ(pngSize(slurp(tmp / "p" / "segmentation.png")), std::make_pair(6 * 64, 64));
    EXPECT_EQ(pngSize(slurp(tmp / "p" / "setup-01.png")), std::make_pair(4 * 48, 48));
    EXPECT_EQ(pngSize(slurp(tmp / "p" / "setup-02.png")), std::make_pair(2 * 48, 48));
    const std::string html = slurp(tmp / "p" / "report.html");
    EXPECT_EQ(occurrences(html, "<span class=\"sw\""), f.plan.segmentation.charts.size());
    EXPECT_NE(html.find("figurine.stl"), std::string::npos);
    EXPECT_NE(html.find("abc123"), std::string::npos);
    EXPECT_NE(html.find("<a href=\"setups/01-side-a090/stock.stl\">128000 mm&#179;</a>"), std::string::npos) << html;
    EXPECT_NE(html.find("<td>2, 5</td>"), std::string::npos);
    EXPECT_NE(html.find("90.0&#176;"), std::string::npos);
    EXPECT_NE(html.find("<img src=\"setup-02.png\""), std::string::npos);
    EXPECT_NE(html.find(std::to_string(f.plan.segmentation.charts.size()) + " (seed"), std::string::npos);
}

TEST(PlanReport, SameBytesTwiceAndNoSetupsSaysHowToGetThem)
{
    const Fixture& f = fixture();
    test::TempDir tmp;
    PlanReportOptions options;
    options.imageSize = 48;
    writePlanReport(f.plan, f.params, PlanSource{"m.stl", ""}, {}, tmp / "a", options);
    writePlanReport(f.plan, f.params, PlanSource{"m.stl", ""}, {}, tmp / "b", options);
    for (const char* name : {"report.html", "saliency.png", "segmentation.png"})
        EXPECT_EQ(slurp(tmp / "a" / name), slurp(tmp / "b" / name)) << name;
    EXPECT_FALSE(fs::exists(tmp / "a" / "setup-01.png"));
    EXPECT_NE(slurp(tmp / "a" / "report.html").find("fresa plan --fabrication"), std::string::npos);
}

TEST(PlanReport, AnImageSizeOutOfRangeWritesNothing)
{
    const Fixture& f = fixture();
    test::TempDir tmp;
    PlanReportOptions options;
    options.imageSize = 8;
    EXPECT_THROW(writePlanReport(f.plan, f.params, PlanSource{}, {}, tmp / "x", options), core::UsageError);
    EXPECT_FALSE(fs::exists(tmp / "x"));
}

} // namespace
} // namespace fresa::cam
