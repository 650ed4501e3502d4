// End-to-end tests of `fresa compose`: operations, messages, exit codes and atomic outputs.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "test_support.hpp"

#include "fresa/composer/character_io.hpp"
#include "fresa/core/io.hpp"

#include <gtest/gtest.h>

#include <map>

namespace {

namespace fs = std::filesystem;
using fresa::test::RunResult;
using fresa::test::TempDir;

const fs::path kBcn = "/usr/share/assimp/models/X/BCN_Epileptic.X";

RunResult run(const std::string& args) { return fresa::test::runFresa(args, 120); }
std::string q(const fs::path& p)
{
    std::string s = p.string();  // (not "'" + s: GCC 12 warns -Wrestrict on it when inlined)
    s.insert(s.begin(), '\'');
    s.push_back('\'');
    return s;
}
std::size_t fileCount(const fs::path& dir)
{
    std::size_t n = 0;
    for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file();
    return n;
}

} // namespace

TEST(ComposeCli, RemoveWritesTheCharacterTheLayoutAndTheFabricationMesh)
{
    if (!fs::exists(kBcn)) GTEST_SKIP() << kBcn << " absent";
    TempDir tmp;
    fs::create_directories(tmp.path());
    const RunResult r = run("compose --in " + q(kBcn) + " --op remove:BCN_Epileptic:B_UpperArm_Left -o " +
                            q(tmp / "out.glb") + " --fabrication " + q(tmp / "out.stl") +
                            " --fabrication-voxel-size 0.02");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("FE"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("BQ"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("out.obj"), std::string::npos) << r.output;
    EXPECT_TRUE(fs::exists(tmp / "out.glb"));
    EXPECT_TRUE(fs::exists(tmp / "out.obj"));
    EXPECT_TRUE(fs::exists(tmp / "out.stl"));
    EXPECT_EQ(fileCount(tmp.path()), 3u);  // no temporary file left
    const auto back = fresa::composer::loadCharacter(tmp / "out.glb");
    EXPECT_EQ(back.joints.size(), 54u - 8u);  // the upper arm's subtree (8 joints) is gone
    EXPECT_LT(fresa::composer::findJoint(back, "B_Hand_Left"), 0);
    // The fabrication STL is closed: every edge in two triangles.
    const auto m = fresa::core::readMesh(tmp / "out.stl");
    std::map<std::pair<fresa::core::Index, fresa::core::Index>, int> uses;
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto t = m.face(f);
        for (std::size_t k = 0; k < 3; ++k) {
            const auto a = t[k], b = t[(k + 1) % 3];
            ++uses[{std::min(a, b), std::max(a, b)}];
        }
    }
    std::size_t notTwo = 0;
    for (const auto& [e, n] : uses) notTwo += n != 2;
    EXPECT_GT(m.faceCount(), 1000u);
    EXPECT_EQ(notTwo, 0u);
}

TEST(ComposeCli, BadJointNamesRootsAndLeavesAreRefusedWithoutOutput)
{
    if (!fs::exists(kBcn)) GTEST_SKIP() << kBcn << " absent";
    TempDir tmp;
    fs::create_directories(tmp.path());
    const std::string out = " -o " + q(tmp / "out.glb");
    // A misspelt joint: usage error with the nearest names.
    RunResult r = run("compose --in " + q(kBcn) + " --op remove:BCN_Epileptic:B_Knee_Lft" + out);
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("no joint 'B_Knee_Lft'"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("nearest: B_Knee_Left"), std::string::npos) << r.output;
    // Root and leaf, named by index.
    r = run("compose --in " + q(kBcn) + " --op remove:0:B_Root_Pelvis_L" + out);
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("is a root"), std::string::npos) << r.output;
    r = run("compose --in " + q(kBcn) + " --op detach:BCN_Epileptic:B_Toe_Left" + out);
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("is a leaf"), std::string::npos) << r.output;
    // Unknown input name, bad operation, bad hardness, missing -o.
    r = run("compose --in " + q(kBcn) + " --op remove:Nobody:B_Knee_Left" + out);
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("0 = BCN_Epileptic"), std::string::npos) << r.output;
    r = run("compose --in " + q(kBcn) + " --op cut:BCN_Epileptic:B_Knee_Left" + out);
    EXPECT_EQ(r.exitCode, 2) << r.output;
    r = run("compose --in " + q(kBcn) + " --op remove:BCN_Epileptic:B_Knee_Left:1.5" + out);
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("hardness"), std::string::npos) << r.output;
    r = run("compose --in " + q(kBcn) + " --op remove:BCN_Epileptic:B_Knee_Left");
    EXPECT_EQ(r.exitCode, 2) << r.output;
    // A placement for an operation that is not a replace.
    r = run("compose --in " + q(kBcn) + " --op remove:BCN_Epileptic:B_Knee_Left --place 1:0,0,1" + out);
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("is not a replace"), std::string::npos) << r.output;
    // A missing input file: bad input, exit 1.
    r = run("compose --in " + q(tmp / "missing.glb") + " --op remove:missing:B_Knee_Left" + out);
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find("missing.glb"), std::string::npos) << r.output;
    // A fabrication re-mesh refused by its memory guard: nothing is written at all.
    r = run("compose --in " + q(kBcn) + " --op remove:BCN_Epileptic:B_Knee_Left" + out + " --fabrication " +
            q(tmp / "out.stl") + " --fabrication-voxel-size 0.0005 --fabrication-memory-limit 0.01");
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_EQ(fileCount(tmp.path()), 0u);
    // The help lists the command and says where the quad layout goes.
    r = run("compose --help");
    EXPECT_EQ(r.exitCode, 0);
    EXPECT_NE(r.output.find(".obj"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("--fabrication-voxel-size"), std::string::npos) << r.output;
    EXPECT_NE(run("--help").output.find("compose"), std::string::npos);
}
