// Regression tests of compose() on the assimp test characters that failed before: the inside-out FBX, BCN's unblended head detach, BCN's arm replaced by Testwuson's.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/character_io.hpp"
#include "fresa/composer/compose.hpp"
#include "fresa/core/error.hpp"

#include "test_shapes.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

using namespace fresa;
using composer::Character;
using composer::ComposeOperation;
using composer::Operation;

namespace {

const std::filesystem::path kModels = "/usr/share/assimp/models";
const std::filesystem::path kFbx = kModels / "FBX/animation_with_skeleton.fbx";
const std::filesystem::path kBcn = kModels / "X/BCN_Epileptic.X";
const std::filesystem::path kWuson = kModels / "X/Testwuson.X";

#define REQUIRE_MODEL(path) \
    if (!std::filesystem::exists(path)) GTEST_SKIP() << (path) << " absent (install assimp-testmodels)"

double signedVolume(const core::Mesh& m)
{
    double v = 0;
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto idx = m.face(f);
        for (std::size_t k = 1; k + 1 < idx.size(); ++k)
            v += m.vertices[idx[0]].dot(m.vertices[idx[k]].cross(m.vertices[idx[k + 1]])) / 6.0;
    }
    return v;
}

struct EdgeCounts {
    std::size_t border = 0, nonManifold = 0, misoriented = 0;
};
EdgeCounts edgeCounts(const core::Mesh& m)
{
    std::map<std::pair<core::Index, core::Index>, std::vector<int>> uses;
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto idx = m.face(f);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            const core::Index a = idx[k], b = idx[(k + 1) % idx.size()];
            uses[{std::min(a, b), std::max(a, b)}].push_back(a < b ? 1 : -1);
        }
    }
    EdgeCounts e;
    for (const auto& [edge, u] : uses) {
        e.border += u.size() == 1;
        e.nonManifold += u.size() > 2;
        e.misoriented += u.size() == 2 && u[0] == u[1];
    }
    return e;
}

/// The invariants of issue #8 on a one-input result: weights sum to 1 on every vertex, kept
/// faces and vertices bit-exact (positions, corners, weights where the joints map one to
/// one), new triangles only, no non-manifold or misoriented edge anywhere.
void expectInvariants(const composer::ComposeResult& r, const Character& in)
{
    const Character& out = r.character;
    composer::validateCharacter(out, "result");
    ASSERT_EQ(out.weights.vertexCount(), out.mesh.vertexCount());
    std::size_t badSum = 0;
    for (std::size_t v = 0; v < out.mesh.vertexCount(); ++v)
        badSum += out.weights.influences(v).empty() || !(std::abs(out.weights.sum(v) - 1.0) <= 1e-12);
    EXPECT_EQ(badSum, 0u);
    const auto& p = r.provenance;
    for (std::size_t f = 0; f < p.keptFaces; ++f) {
        ASSERT_EQ(p.faceInput[f], 0);
        const auto src = in.mesh.face(std::size_t(p.sourceFace[f]));
        const auto dst = out.mesh.face(f);
        ASSERT_EQ(src.size(), dst.size());
        for (std::size_t k = 0; k < src.size(); ++k) {
            ASSERT_EQ(core::Index(p.sourceVertex[dst[k]]), src[k]);
            ASSERT_TRUE(out.mesh.vertices[dst[k]] == in.mesh.vertices[src[k]]);
        }
    }
    for (std::size_t f = p.keptFaces; f < out.mesh.faceCount(); ++f) EXPECT_EQ(out.mesh.faceSize(f), 3u);
    // Kept rows on surviving joints are copies (by joint name).
    std::size_t checked = 0, changed = 0;
    for (std::size_t v = 0; v < out.mesh.vertexCount(); ++v) {
        if (p.vertexInput[v] < 0) continue;
        const auto row = in.weights.influences(std::size_t(p.sourceVertex[v]));
        if (row.size() > 4) continue;
        std::map<std::string, double> want, got;
        for (const auto& e : row) want[in.joints[e.joint].name] = e.weight;
        for (const auto& e : out.weights.influences(v)) got[out.joints[e.joint].name] = e.weight;
        bool survive = got.size() == want.size();
        for (const auto& [n, w] : want) survive = survive && got.count(n);
        if (!survive) continue;
        ++checked;
        changed += got != want;
    }
    EXPECT_EQ(changed, 0u) << "of " << checked;
    const auto e = edgeCounts(out.mesh);
    EXPECT_EQ(e.nonManifold, 0u);
    EXPECT_EQ(e.misoriented, 0u);
    EXPECT_EQ(composer::rootJoints(out.joints).size(), 1u);
}

composer::ComposeResult run(const Character& c, Operation o, const std::string& joint)
{
    ComposeOperation op;
    op.operation = o;
    op.input = 0;
    op.joint = composer::findJoint(c, joint);
    EXPECT_GE(op.joint, 0) << joint;
    core::NullProgress progress;
    return composer::compose({c}, {op}, {}, progress);
}

} // namespace

TEST(OrientClosedComponents, ReversesOnlyTheClosedInsideOutComponent)
{
    // Box 1 inside out, box 2 outward, box 3 inside out but open (one face missing).
    const core::Mesh box = test::boxMesh({0, 0, 0}, {1, 1, 1});
    core::Mesh m;
    std::vector<core::Index> corners;
    for (int b = 0; b < 3; ++b) {
        const auto offset = static_cast<core::Index>(m.vertexCount());
        for (const auto& p : box.vertices) m.addVertex(p + core::Vec3(3.0 * b, 0, 0));
        for (std::size_t f = 0; f < box.faceCount() - (b == 2 ? 1 : 0); ++f) {
            corners.clear();
            for (core::Index v : box.face(f)) corners.push_back(v + offset);
            if (b != 1) std::reverse(corners.begin(), corners.end());
            m.addFace(corners);
        }
    }
    const core::Mesh before = m;
    ASSERT_GT(signedVolume(box), 0.0);
    const composer::OrientationRepair r = composer::orientClosedComponentsOutward(m);
    EXPECT_EQ(r.components, 3u);
    EXPECT_EQ(r.closedComponents, 2u);
    EXPECT_EQ(r.flippedComponents, 1u);
    EXPECT_EQ(r.flippedFaces, box.faceCount());
    EXPECT_TRUE(m.vertices == before.vertices);
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto a = before.face(f), b = m.face(f);
        ASSERT_EQ(a.size(), b.size());
        const bool flipped = f < box.faceCount();
        for (std::size_t k = 0; k < a.size(); ++k)
            EXPECT_EQ(b[k], flipped ? a[(a.size() - k) % a.size()] : a[k]) << "face " << f;
    }
    // Now every closed component faces outward: a second pass changes nothing.
    const core::Mesh once = m;
    EXPECT_EQ(composer::orientClosedComponentsOutward(m).flippedComponents, 0u);
    EXPECT_TRUE(m == once);
}

TEST(ComposeModels, InsideOutFbxLoadsOutwardAndRemoveDetachWork)
{
    REQUIRE_MODEL(kFbx);
    // The file's closed tube faces inward (its normals too): the loader reverses it.
    composer::LoadOptions raw;
    raw.orientOutward = false;
    const Character asFile = composer::loadCharacter(kFbx, raw);
    composer::LoadReport report;
    const Character c = composer::loadCharacter(kFbx, {}, &report);
    EXPECT_LT(signedVolume(asFile.mesh), 0.0);
    EXPECT_GT(signedVolume(c.mesh), 0.0);
    EXPECT_NEAR(signedVolume(c.mesh), -signedVolume(asFile.mesh), 1e-6 * std::abs(signedVolume(c.mesh)));
    bool warned = false;
    for (const auto& w : report.warnings) warned = warned || w.find("inside out") != std::string::npos;
    EXPECT_TRUE(warned);
    EXPECT_TRUE(c.mesh.vertices == asFile.mesh.vertices);
    EXPECT_TRUE(c.weights == asFile.weights);
    {
        const auto e = edgeCounts(c.mesh);
        ASSERT_EQ(e.border + e.nonManifold + e.misoriented, 0u);  // closed: so must the results be
    }
    // Remove in the first chain (a cut, stitched), detach with and without preserved faces:
    // Bone.003's subtree weighs no vertex 1 (the weights spread over the whole tube), so its
    // part is all new surface.
    struct Case {
        Operation op;
        const char* joint;
        bool preservesFaces;
    };
    for (const Case k : {Case{Operation::Remove, "Bone.003", true}, Case{Operation::Detach, "Bone.010", true},
                         Case{Operation::Detach, "Bone.003", false}}) {
        SCOPED_TRACE(k.joint);
        const auto r = run(c, k.op, k.joint);
        expectInvariants(r, c);
        const auto& st = r.statistics;
        EXPECT_EQ(st.keptFaces > 0, k.preservesFaces);
        EXPECT_GT(st.newTriangles, 100u);
        ASSERT_EQ(st.operations.size(), 1u);
        EXPECT_EQ(st.operations[0].stitch.unresolved, 0u);
        if (k.preservesFaces) {
            EXPECT_EQ(st.operations[0].stitch.pairs, 1u);
        }
        // Closed input -> closed result: every border of the new surface is a seam on the
        // preserved border (same vertex indices), and the fabrication mesh is closed.
        const auto e = edgeCounts(r.character.mesh);
        EXPECT_EQ(e.border, 0u);
        core::NullProgress progress;
        composer::FabricationReport fab;
        const core::Mesh m = composer::fabricationMesh(r.character.mesh, {}, progress, &fab);
        EXPECT_EQ(fab.borderEdges, 0u);
        EXPECT_EQ(fab.nonManifoldEdges, 0u);
        const auto fe = edgeCounts(m);
        EXPECT_EQ(fe.border + fe.nonManifold + fe.misoriented, 0u);
        EXPECT_GT(signedVolume(m), 0.0);
    }
}

TEST(ComposeModels, BcnHeadDetachNeedsNoFieldAndKeepsTheHeadExactly)
{
    REQUIRE_MODEL(kBcn);
    const Character c = composer::loadCharacter(kBcn);
    // The head meshes are separate components weighted wholly to B_Root_Neck_H's subtree
    // (rigid, kept); the body's are wholly off it (discarded): nothing is blended.
    const auto r = run(c, Operation::Detach, "B_Root_Neck_H");
    expectInvariants(r, c);
    const auto& st = r.statistics;
    ASSERT_EQ(st.operations.size(), 1u);
    EXPECT_EQ(st.operations[0].blendedFaces, 0u);
    EXPECT_EQ(st.newTriangles, 0u);
    EXPECT_EQ(st.keptFaces, st.operations[0].preservedFaces);
    EXPECT_GT(st.keptFaces, 1000u);
    EXPECT_EQ(r.character.mesh.faceCount(), st.keptFaces);
    // The result's skeleton is the neck's subtree (seed 4.2.1), root B_Root_Neck_H.
    const int root = composer::rootJoints(r.character.joints).front();
    EXPECT_EQ(r.character.joints[std::size_t(root)].name, "B_Root_Neck_H");
    EXPECT_LT(composer::findJoint(r.character, "B_Spine1"), 0);
    // Every kept vertex keeps its row exactly: the subtree's joints all survive.
    for (std::size_t v = 0; v < r.character.mesh.vertexCount(); ++v) {
        const auto want = c.weights.influences(std::size_t(r.provenance.sourceVertex[v]));
        const auto got = r.character.weights.influences(v);
        if (want.size() > 4) continue;
        ASSERT_EQ(want.size(), got.size()) << v;
        for (std::size_t k = 0; k < want.size(); ++k) {
            EXPECT_EQ(c.joints[want[k].joint].name, r.character.joints[got[k].joint].name);
            EXPECT_EQ(want[k].weight, got[k].weight);
        }
    }
}

TEST(ComposeModels, BcnArmReplacedByTestwusonLegStitchesBothBorders)
{
    REQUIRE_MODEL(kBcn);
    REQUIRE_MODEL(kWuson);
    // Issue #8 case c: the donor's cut lies beside the receiver's preserved shoulder (both
    // select values 1 there) and, for the forearm, the two cuts are close together. Before,
    // the isosurface missed the donor's border (eq. 4.4's average) and the deletion of
    // vertices whose closest face is preserved split the new surface: one border left open.
    const Character bcn = composer::loadCharacter(kBcn);
    const Character wuson = composer::loadCharacter(kWuson);
    for (const auto& [receiverJoint, donorJoint] :
         {std::pair{"B_UpperArm_Left", "ForeLeg_L_02"}, std::pair{"B_ForeArm_Left", "ForeLeg_L_03"}}) {
        SCOPED_TRACE(receiverJoint);
        ComposeOperation op;
        op.operation = Operation::Replace;
        op.input = 0;
        op.joint = composer::findJoint(bcn, receiverJoint);
        op.donorInput = 1;
        op.donorJoint = composer::findJoint(wuson, donorJoint);
        ASSERT_GE(op.joint, 0);
        ASSERT_GE(op.donorJoint, 0);
        core::NullProgress progress;
        const auto r = composer::compose({bcn, wuson}, {op}, {}, progress);
        const auto& st = r.statistics;
        ASSERT_EQ(st.operations.size(), 1u);
        const auto& ss = st.operations[0].stitch;
        EXPECT_EQ(ss.preservedChains, 2u);
        EXPECT_EQ(ss.pairs, 2u);  // each preserved border got one loop of the new surface
        EXPECT_EQ(ss.unresolved, 0u);
        for (const auto& w : st.warnings) ADD_FAILURE() << w;
        const Character& out = r.character;
        composer::validateCharacter(out, "result");
        const auto& p = r.provenance;
        // Weights sum to 1 everywhere.
        std::size_t badSum = 0;
        for (std::size_t v = 0; v < out.mesh.vertexCount(); ++v)
            badSum += out.weights.influences(v).empty() || !(std::abs(out.weights.sum(v) - 1.0) <= 1e-12);
        EXPECT_EQ(badSum, 0u);
        // Preserved faces keep their corners and positions exactly (the donor's as placed).
        const Character placed = composer::transformCharacter(wuson, p.placement[1]);
        const Character* src[2] = {&bcn, &placed};
        for (std::size_t f = 0; f < p.keptFaces; ++f) {
            const int i = p.faceInput[f];
            ASSERT_TRUE(i == 0 || i == 1);
            const auto a = src[i]->mesh.face(std::size_t(p.sourceFace[f]));
            const auto b = out.mesh.face(f);
            ASSERT_EQ(a.size(), b.size());
            for (std::size_t k = 0; k < a.size(); ++k) {
                ASSERT_EQ(p.vertexInput[b[k]], i);
                ASSERT_EQ(core::Index(p.sourceVertex[b[k]]), a[k]);
                ASSERT_TRUE(out.mesh.vertices[b[k]] == src[i]->mesh.vertices[a[k]]);
            }
        }
        // Preserved rows whose joints all survive under their names are copies.
        std::size_t checked = 0, changed = 0;
        for (std::size_t v = 0; v < out.mesh.vertexCount(); ++v) {
            const int i = p.vertexInput[v];
            if (i < 0) continue;
            const auto row = src[i]->weights.influences(std::size_t(p.sourceVertex[v]));
            if (row.size() > 4) continue;
            std::map<std::string, double> want, got;
            for (const auto& e : row) want[src[i]->joints[e.joint].name] = e.weight;
            for (const auto& e : out.weights.influences(v)) got[out.joints[e.joint].name] = e.weight;
            bool survive = got.size() == want.size();
            for (const auto& [n, w] : want) survive = survive && got.count(n);
            if (!survive) continue;
            ++checked;
            changed += got != want;
        }
        EXPECT_GT(checked, 1000u);
        EXPECT_EQ(changed, 0u) << "of " << checked;
        // The new surface: triangles, no non-manifold or misoriented edge, and no border edge
        // of its own: its border is exactly the preserved borders (shared vertex indices).
        std::map<std::pair<core::Index, core::Index>, std::vector<std::size_t>> uses;
        for (std::size_t f = 0; f < out.mesh.faceCount(); ++f) {
            const auto idx = out.mesh.face(f);
            for (std::size_t k = 0; k < idx.size(); ++k) {
                const core::Index a = idx[k], b = idx[(k + 1) % idx.size()];
                uses[{std::min(a, b), std::max(a, b)}].push_back(f);
            }
        }
        std::size_t newBorder = 0, nonManifold = 0;
        for (const auto& [edge, faces] : uses) {
            bool touchesNew = false;
            for (std::size_t f : faces) touchesNew = touchesNew || f >= p.keptFaces;
            if (!touchesNew) continue;
            newBorder += faces.size() == 1;
            nonManifold += faces.size() > 2;
        }
        EXPECT_GT(st.newTriangles, 100u);
        EXPECT_EQ(newBorder, 0u);
        EXPECT_EQ(nonManifold, 0u);
        const auto e = edgeCounts(out.mesh);
        EXPECT_EQ(e.nonManifold, 0u);
        EXPECT_EQ(e.misoriented, 0u);
    }
}
