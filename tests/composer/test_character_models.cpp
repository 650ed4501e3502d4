// Tests of character loading on assimp's test models (Debian package assimp-testmodels).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/character.hpp"
#include "fresa/composer/character_io.hpp"
#include "fresa/core/error.hpp"

#include "test_support.hpp"

#include <cmath>
#include <set>

using namespace fresa;
using composer::Character;

namespace {

const std::filesystem::path kModels = "/usr/share/assimp/models";

struct ModelCase {
    const char* file;
    /// bones (joints with weights) in the file; the issue says 13 for the FBX, but it has 14
    /// weighted bones, Bone and Bone.001..Bone.013, under a weightless "Armature"
    std::size_t bones;
    std::size_t minQuads;
};

void PrintTo(const ModelCase& m, std::ostream* os) { *os << m.file; }

class CharacterModels : public ::testing::TestWithParam<ModelCase> {};

/// Joints that are bones (appear in some vertex's weights).
std::size_t weightedJoints(const Character& c)
{
    std::size_t n = 0;
    for (const auto k : composer::influencedVertexCounts(c)) n += k > 0;
    return n;
}

} // namespace

TEST_P(CharacterModels, LoadsATreeWithNormalisedWeights)
{
    const ModelCase& m = GetParam();
    const auto path = kModels / m.file;
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent (install assimp-testmodels)";
    composer::LoadReport report;
    const Character c = composer::loadCharacter(path, {}, &report);
    for (const auto& w : report.warnings) std::cout << "    " << m.file << ": " << w << "\n";
    std::cout << "    " << m.file << ": " << report.reader << ", " << report.vertices << " vertices, " << report.faces
              << " faces (" << report.quads << " quads, " << report.triangles << " triangles), " << report.joints
              << " joints, bbox " << report.bounds.size().transpose() << "\n";
    EXPECT_EQ(c.name, path.stem().string());
    composer::validateCharacter(c, m.file);  // a forest with unique names
    EXPECT_EQ(report.roots, 1u);
    EXPECT_GE(c.joints.size(), m.bones);
    EXPECT_LE(weightedJoints(c), m.bones);
    EXPECT_GT(weightedJoints(c), 0u);
    EXPECT_GE(report.quads, m.minQuads);
    std::size_t bad = 0;
    for (std::size_t v = 0; v < c.weights.vertexCount(); ++v)
        if (!(std::abs(c.weights.sum(v) - 1.0) < 1e-9)) ++bad;
    EXPECT_EQ(bad, 0u);
    ASSERT_TRUE(report.bounds.valid());
    EXPECT_GT(report.bounds.diagonal(), 0.0);
    EXPECT_LT(report.bounds.diagonal(), 1e5);
    // The skeleton sits in the bind pose, where the mesh is.
    for (const auto& j : c.joints)
        EXPECT_LT((j.globalRest * j.inverseBind - composer::Matrix4::Identity()).cwiseAbs().maxCoeff(), 1e-6) << j.name;
    // The tree printout has one line per joint plus the header.
    const std::string tree = composer::skeletonTree(c);
    EXPECT_EQ(static_cast<std::size_t>(std::count(tree.begin(), tree.end(), '\n')), c.joints.size() + 1);
}

TEST_P(CharacterModels, GltfRoundTripThroughTinygltfAndAssimp)
{
    const ModelCase& m = GetParam();
    const auto path = kModels / m.file;
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent (install assimp-testmodels)";
    const Character c = composer::loadCharacter(path);
    test::TempDir dir;
    const auto out = dir / (c.name + ".glb");
    const auto saved = composer::saveCharacterGltf(c, out);
    std::cout << "    " << m.file << ": " << saved.truncatedVertices << " vertices truncated to 4 influences (max dropped "
              << saved.maxDroppedWeight << ")\n";
    const double tol = 1e-6 * std::max(1.0, c.mesh.bounds().diagonal());  // float32 positions
    for (const bool viaAssimp : {false, true}) {
        SCOPED_TRACE(viaAssimp ? "assimp" : "tinygltf");
        const Character back = viaAssimp ? composer::loadAssimpCharacter(out) : composer::loadGltfCharacter(out);
        // Same joints: names and parents.
        ASSERT_EQ(back.joints.size(), c.joints.size());
        for (const auto& j : c.joints) {
            const int k = composer::findJoint(back, j.name);
            ASSERT_GE(k, 0) << j.name;
            const int p = back.joints[static_cast<std::size_t>(k)].parent;
            EXPECT_EQ(p < 0 ? std::string() : back.joints[static_cast<std::size_t>(p)].name,
                      j.parent < 0 ? std::string() : c.joints[static_cast<std::size_t>(j.parent)].name);
            EXPECT_LT((back.joints[static_cast<std::size_t>(k)].globalRest - j.globalRest).cwiseAbs().maxCoeff(), tol);
        }
        std::vector<std::uint32_t> jointMap(back.joints.size());
        for (std::size_t j = 0; j < back.joints.size(); ++j)
            jointMap[j] = static_cast<std::uint32_t>(composer::findJoint(c, back.joints[j].name));
        // Same positions and truncated weights: tinygltf keeps the vertex order; assimp may
        // weld, so match each of its vertices to an original one at the same position.
        std::multimap<double, std::size_t> byX;
        for (std::size_t v = 0; v < c.mesh.vertexCount(); ++v) byX.emplace(c.mesh.vertices[v].x(), v);
        if (!viaAssimp) {
            ASSERT_EQ(back.mesh.vertexCount(), c.mesh.vertexCount());
        }
        std::size_t unmatched = 0, badWeights = 0;
        for (std::size_t v = 0; v < back.mesh.vertexCount(); ++v) {
            const auto& p = back.mesh.vertices[v];
            std::vector<std::size_t> cand;
            if (!viaAssimp) cand.push_back(v);
            else
                for (auto it = byX.lower_bound(p.x() - tol); it != byX.end() && it->first <= p.x() + tol; ++it) cand.push_back(it->second);
            bool pos = false, w = false;
            for (const auto o : cand) {
                if ((c.mesh.vertices[o] - p).cwiseAbs().maxCoeff() > tol) continue;
                pos = true;
                std::vector<composer::Influence> e(c.weights.influences(o).begin(), c.weights.influences(o).end());
                if (e.size() > 4) e.resize(4);  // already sorted by decreasing weight
                double s = 0;
                for (const auto& x : e) s += x.weight;
                double err = 0;
                std::map<std::uint32_t, double> got;
                for (const auto& x : back.weights.influences(v)) got[jointMap[x.joint]] += x.weight;
                for (const auto& x : e) err = std::max(err, std::abs(x.weight / s - got[x.joint]));
                double total = 0;
                for (const auto& [j, x] : got) total += x;
                err = std::max(err, std::abs(total - 1.0));
                if (err <= 1e-6) w = true;
            }
            unmatched += !pos;
            badWeights += pos && !w;
        }
        EXPECT_EQ(unmatched, 0u);
        EXPECT_EQ(badWeights, 0u);
        if (viaAssimp) EXPECT_GT(back.mesh.vertexCount(), 0u);
        else EXPECT_EQ(back.mesh.faceCount(), saved.triangles);
    }
}

INSTANTIATE_TEST_SUITE_P(AssimpTestModels, CharacterModels,
                         ::testing::Values(ModelCase{"X/BCN_Epileptic.X", 54, 0}, ModelCase{"X/Testwuson.X", 37, 0},
                                           ModelCase{"FBX/animation_with_skeleton.fbx", 14, 1056},
                                           ModelCase{"glTF2/simple_skin/simple_skin.gltf", 2, 0}),
                         [](const auto& info) {
                             std::string n = std::filesystem::path(info.param.file).stem().string();
                             for (char& ch : n) if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                             return n;
                         });

TEST(CharacterModelsFbx, PureQuadSurvives)
{
    const auto path = kModels / "FBX/animation_with_skeleton.fbx";
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent";
    const Character c = composer::loadCharacter(path);
    EXPECT_TRUE(c.mesh.isQuadMesh());
    EXPECT_EQ(c.mesh.faceCount(), 1056u);
    // Welded: a closed quad surface has every edge in exactly two faces.
    std::map<std::pair<core::Index, core::Index>, int> edges;
    for (std::size_t f = 0; f < c.mesh.faceCount(); ++f) {
        const auto fv = c.mesh.face(f);
        for (std::size_t i = 0; i < fv.size(); ++i) {
            auto a = fv[i], b = fv[(i + 1) % fv.size()];
            edges[{std::min(a, b), std::max(a, b)}]++;
        }
    }
    std::size_t notTwo = 0;
    for (const auto& [e, n] : edges) notTwo += n != 2;
    EXPECT_EQ(notTwo, 0u);
}
