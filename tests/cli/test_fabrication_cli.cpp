// SPDX-License-Identifier: GPL-3.0-or-later
// `fresa plan --fabrication`: the per-setup stock and target meshes and fabrication.json,
// identical from two separate runs.
#include "fresa/core/io.hpp"

#include "test_shapes.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <fstream>

namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), {}};
}

TEST(FabricationCli, WritesEverySetupsStockAndTargetAndTwoRunsAreIdentical)
{
    const fresa::test::TempDir dir;
    const fs::path model = dir / "box.stl";
    fresa::core::writeMesh(fresa::test::boxMesh({0, 0, 0}, {40, 24, 18}), model);
    const std::string common = " --fabrication --fab-resolution 1.5 --axis-candidates 60 --side-directions 8"
                               " --taubin-iterations 0 --model-height 40 --stock-diameter 50 --stock-length 60";
    const auto a = fresa::test::runFresa("plan '" + model.string() + "' -o '" + (dir / "a").string() + "'" + common, 300);
    ASSERT_EQ(a.exitCode, 0) << a.output;
    EXPECT_NE(a.output.find("fabrication:"), std::string::npos) << a.output;
    const nlohmann::json j = nlohmann::json::parse(slurp(dir / "a" / "fabrication.json"));
    EXPECT_EQ(j.at("format"), "fresa-fabrication");
    ASSERT_GE(j.at("setups").size(), 3u);  // sides and the two ends
    double previous = 1e300;
    for (const auto& s : j.at("setups")) {
        const std::string stock = s.at("stock"), target = s.at("target");
        EXPECT_TRUE(fs::exists(dir / "a" / stock)) << stock;
        EXPECT_TRUE(fs::exists(dir / "a" / target)) << target;
        // Each setup starts from what the previous one left.
        const fresa::core::Mesh t = fresa::core::readMesh(dir / "a" / target);
        EXPECT_GT(t.faceCount(), 0u);
        const double v = s.at("target_volume_mm3");
        EXPECT_LE(v, previous + 1e-6);
        previous = v;
    }
    // The box is 40 x 24 x 18 mm (scaled to 40 mm: unchanged): the last target holds the box
    // and no more than two grid cells (1.5 mm) around it.
    EXPECT_GE(previous, 0.99 * 40.0 * 24 * 18);
    EXPECT_LE(previous, (40.0 + 6) * (24 + 6) * (18 + 6));
    const auto b = fresa::test::runFresa("plan '" + model.string() + "' -o '" + (dir / "b").string() + "'" + common, 300);
    ASSERT_EQ(b.exitCode, 0) << b.output;
    EXPECT_EQ(slurp(dir / "a" / "fabrication.json"), slurp(dir / "b" / "fabrication.json"));
    for (const auto& s : j.at("setups")) {
        const std::string target = s.at("target");
        EXPECT_EQ(slurp(dir / "a" / target), slurp(dir / "b" / target)) << target << " differs between two runs";
    }
}

} // namespace
