// Tests of composer::compose (the SkinMixer queue, seed 4.2.7) and fabricationMesh on assimp's test characters and boxes.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/character_io.hpp"
#include "fresa/composer/compose.hpp"
#include "fresa/core/error.hpp"

#include "test_shapes.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <map>
#include <set>

using namespace fresa;
using composer::Character;
using composer::ComposeOperation;
using composer::Operation;

namespace {

const std::filesystem::path kBcn = "/usr/share/assimp/models/X/BCN_Epileptic.X";

#define REQUIRE_BCN()                                                                                              \
    if (!std::filesystem::exists(kBcn)) GTEST_SKIP() << kBcn << " absent (install assimp-testmodels)"

const Character& bcn()
{
    static const Character c = composer::loadCharacter(kBcn);
    return c;
}

ComposeOperation removeOp(const Character& c, const std::string& joint)
{
    ComposeOperation op;
    op.operation = Operation::Remove;
    op.input = 0;
    op.joint = composer::findJoint(c, joint);
    return op;
}

/// Results shared by several tests (each compose takes about half a second).
const composer::ComposeResult& cached(const std::string& key)
{
    static std::map<std::string, composer::ComposeResult> results;
    if (auto it = results.find(key); it != results.end()) return it->second;
    const Character& c = bcn();
    core::NullProgress progress;
    if (key == "replace knee") {
        ComposeOperation op;
        op.operation = Operation::Replace;
        op.input = 0;
        op.joint = composer::findJoint(c, "B_Knee_Left");
        op.donorInput = 1;
        op.donorJoint = op.joint;
        Character donor = c;
        donor.name = "donor";
        return results.emplace(key, composer::compose({c, donor}, {op}, {}, progress)).first->second;
    }
    return results.emplace(key, composer::compose({c}, {removeOp(c, key)}, {}, progress)).first->second;
}

struct EdgeCounts {
    std::size_t border = 0, nonManifold = 0, misoriented = 0;
};
/// Edge uses over the faces [first, last) plus every face sharing an edge with them.
EdgeCounts edgeCounts(const core::Mesh& m, std::size_t first = 0, std::size_t last = SIZE_MAX)
{
    last = std::min(last, m.faceCount());
    std::map<std::pair<core::Index, core::Index>, std::vector<int>> uses;
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto idx = m.face(f);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            const core::Index a = idx[k], b = idx[(k + 1) % idx.size()];
            uses[{std::min(a, b), std::max(a, b)}].push_back((a < b ? 1 : -1) * (f >= first && f < last ? 2 : 1));
        }
    }
    EdgeCounts e;
    for (const auto& [edge, u] : uses) {
        bool touched = false;
        for (int x : u) touched = touched || std::abs(x) == 2;
        if (!touched) continue;
        e.border += u.size() == 1;
        e.nonManifold += u.size() > 2;
        e.misoriented += u.size() == 2 && (u[0] > 0) == (u[1] > 0);
    }
    return e;
}

void expectNormalised(const Character& c)
{
    ASSERT_EQ(c.weights.vertexCount(), c.mesh.vertexCount());
    std::size_t bad = 0;
    for (std::size_t v = 0; v < c.mesh.vertexCount(); ++v) {
        const auto row = c.weights.influences(v);
        bad += row.empty() || !(std::abs(c.weights.sum(v) - 1.0) <= 1e-12);
        for (const auto& e : row) bad += !(e.weight > 0.0) || e.joint >= c.joints.size();
    }
    EXPECT_EQ(bad, 0u);
}

/// One root, every parent index valid, no cycle (a tree).
void expectTree(const std::vector<composer::Joint>& joints)
{
    EXPECT_EQ(composer::rootJoints(joints).size(), 1u);
    for (std::size_t j = 0; j < joints.size(); ++j) {
        int a = joints[j].parent, steps = 0;
        while (a >= 0 && steps <= int(joints.size())) a = joints[std::size_t(a)].parent, ++steps;
        EXPECT_LE(steps, int(joints.size())) << joints[j].name;
    }
}

/// Kept faces and vertices: same corners, same positions (of the placed input), bit for bit.
void expectKeptExact(const composer::ComposeResult& r, const std::vector<Character>& placed)
{
    const auto& p = r.provenance;
    const auto& m = r.character.mesh;
    for (std::size_t f = 0; f < p.keptFaces; ++f) {
        ASSERT_GE(p.faceInput[f], 0);
        const auto& in = placed[std::size_t(p.faceInput[f])].mesh;
        const auto src = in.face(std::size_t(p.sourceFace[f]));
        const auto dst = m.face(f);
        ASSERT_EQ(src.size(), dst.size());
        for (std::size_t k = 0; k < src.size(); ++k) {
            ASSERT_EQ(p.vertexInput[dst[k]], p.faceInput[f]);
            ASSERT_EQ(core::Index(p.sourceVertex[dst[k]]), src[k]);
            ASSERT_TRUE(m.vertices[dst[k]] == in.vertices[src[k]]);
        }
    }
    for (std::size_t f = p.keptFaces; f < m.faceCount(); ++f) EXPECT_EQ(m.faceSize(f), 3u);
}

/// Kept vertices whose input row maps joint for joint keep its weights exactly (by joint name).
std::size_t expectKeptWeightsExact(const composer::ComposeResult& r, const std::vector<Character>& inputs)
{
    const auto& p = r.provenance;
    const Character& c = r.character;
    std::size_t checked = 0, bad = 0;
    std::vector<std::string> sourceName(c.joints.size());
    for (std::size_t j = 0; j < c.joints.size(); ++j)
        sourceName[j] = inputs[std::size_t(p.jointInput[j])].joints[std::size_t(p.sourceJoint[j])].name;
    for (std::size_t v = 0; v < c.mesh.vertexCount(); ++v) {
        if (p.vertexInput[v] < 0) continue;
        const Character& in = inputs[std::size_t(p.vertexInput[v])];
        const auto row = in.weights.influences(std::size_t(p.sourceVertex[v]));
        if (row.size() > 4) continue;  // cut to the 4 largest: not exact by design
        std::map<std::string, double> want, got;
        for (const auto& e : row) want[in.joints[e.joint].name] = e.weight;
        for (const auto& e : c.weights.influences(v)) got[sourceName[e.joint]] = e.weight;
        // Rows on joints that did not survive are redirected; the others must be copies.
        bool allSurvive = true;
        for (const auto& [n, w] : want) allSurvive = allSurvive && got.count(n);
        if (!allSurvive || got.size() != want.size()) continue;
        ++checked;
        bad += got != want;
    }
    EXPECT_EQ(bad, 0u);
    return checked;
}

} // namespace

TEST(Compose, RemoveKeepsThePreservedPartExactlyAndClosesTheCut)
{
    REQUIRE_BCN();
    const Character& c = bcn();
    core::NullProgress progress;
    const ComposeOperation op = removeOp(c, "B_Knee_Left");
    const auto& r = cached("B_Knee_Left");
    const Character& out = r.character;
    composer::validateCharacter(out, "result");
    expectNormalised(out);
    expectKeptExact(r, {c});
    EXPECT_GT(expectKeptWeightsExact(r, {c}), 2000u);  // the rest have > 4 influences or redirected joints
    // Skeleton: seed 4.2.1, the knee's subtree (knee, ankle, toe) is gone; the rest as resultSkeleton.
    expectTree(out.joints);
    const auto expected = composer::resultSkeleton(c, {Operation::Remove, op.joint});
    ASSERT_EQ(out.joints.size(), c.joints.size() - 3);
    ASSERT_EQ(out.joints.size(), expected.joints.size());
    for (std::size_t j = 0; j < out.joints.size(); ++j) {
        EXPECT_EQ(out.joints[j].name, expected.joints[j].name);
        EXPECT_EQ(out.joints[j].parent, expected.joints[j].parent);
        EXPECT_TRUE(out.joints[j].globalRest == expected.joints[j].globalRest);
    }
    for (const char* lost : {"B_Knee_Left", "B_Ankle_Left", "B_Toe_Left"}) EXPECT_LT(composer::findJoint(out, lost), 0);
    // The new surface: stitched, no non-manifold or misoriented edge on it or its seam.
    const auto& st = r.statistics;
    ASSERT_EQ(st.operations.size(), 1u);
    EXPECT_EQ(st.operations[0].stitch.pairs, 1u);
    EXPECT_EQ(st.operations[0].stitch.unresolved, 0u);
    EXPECT_GT(st.newTriangles, 100u);
    const auto e = edgeCounts(out.mesh, r.provenance.keptFaces);
    EXPECT_EQ(e.nonManifold, 0u);
    EXPECT_EQ(e.misoriented, 0u);
    EXPECT_EQ(e.border, 0u);  // the cut is closed: the new triangles' borders are all seams
    // Posing (linear blend skinning, the right hip rotated 40 degrees about x at its rest position):
    // no NaN, and the vertices bound only to joints outside the hip's subtree stay put.
    {
        const int hip = composer::findJoint(out, "B_Hip_Right");
        ASSERT_GE(hip, 0);
        const core::Vec3 at = out.joints[std::size_t(hip)].globalRest.topRightCorner<3, 1>();
        Eigen::Affine3d rot = Eigen::Translation3d(at) * Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitX()) *
                              Eigen::Translation3d(-at);
        std::vector<char> moved(out.joints.size(), 0);
        std::vector<composer::Matrix4> skin(out.joints.size());
        for (std::size_t j = 0; j < out.joints.size(); ++j) {
            int a = int(j);
            while (a >= 0 && a != hip) a = out.joints[std::size_t(a)].parent;
            moved[j] = a == hip;
            const composer::Matrix4 g = moved[j] ? composer::Matrix4(rot.matrix() * out.joints[j].globalRest)
                                                 : out.joints[j].globalRest;
            skin[j] = g * out.joints[j].inverseBind;
        }
        std::size_t nan = 0, driftedStatic = 0, movedVertices = 0;
        for (std::size_t v = 0; v < out.mesh.vertexCount(); ++v) {
            Eigen::Vector4d p(0, 0, 0, 0), x;
            x << out.mesh.vertices[v], 1.0;
            bool touched = false;
            for (const auto& e : out.weights.influences(v)) {
                p += e.weight * (skin[e.joint] * x);
                touched = touched || moved[e.joint];
            }
            nan += !p.allFinite();
            if (!touched) driftedStatic += (p.head<3>() - out.mesh.vertices[v]).norm() > 1e-9;
            movedVertices += touched && (p.head<3>() - out.mesh.vertices[v]).norm() > 1e-3;
        }
        EXPECT_EQ(nan, 0u);
        EXPECT_EQ(driftedStatic, 0u);
        EXPECT_GT(movedVertices, 50u);
    }
    // The stage times are measured (not asserted); BQ is not implemented.
    EXPECT_EQ(st.times.quadrangulation, 0.0);
    // Deterministic: the same queue gives the same character bit for bit.
    const auto again = composer::compose({c}, {op}, {}, progress);
    EXPECT_TRUE(again.character == out);
}

TEST(Compose, GltfOutputReloadsThroughAssimpWithTheSameJointsAndWeights)
{
    REQUIRE_BCN();
    const auto& r = cached("B_UpperArm_Left");
    const Character& out = r.character;
    test::TempDir dir;
    const auto file = dir / "composed.glb";
    composer::saveCharacterGltf(out, file);
    EXPECT_TRUE(std::filesystem::exists(dir / "composed.obj"));  // the polygon layout beside it
    const Character back = composer::loadAssimpCharacter(file);
    ASSERT_EQ(back.joints.size(), out.joints.size());
    for (const auto& j : out.joints) {
        const int k = composer::findJoint(back, j.name);
        ASSERT_GE(k, 0) << j.name;
        const int p = back.joints[std::size_t(k)].parent;
        EXPECT_EQ(p < 0 ? std::string() : back.joints[std::size_t(p)].name,
                  j.parent < 0 ? std::string() : out.joints[std::size_t(j.parent)].name);
    }
    // Weights by position (assimp may weld coincident vertices; those must agree anyway).
    const double tol = 1e-6 * out.mesh.bounds().diagonal();
    std::multimap<double, std::size_t> byX;
    for (std::size_t v = 0; v < out.mesh.vertexCount(); ++v) byX.emplace(out.mesh.vertices[v].x(), v);
    std::size_t unmatched = 0, badWeights = 0;
    for (std::size_t v = 0; v < back.mesh.vertexCount(); ++v) {
        const auto& p = back.mesh.vertices[v];
        std::map<std::string, double> got;
        for (const auto& e : back.weights.influences(v)) got[back.joints[e.joint].name] += e.weight;
        bool pos = false, same = false;
        for (auto it = byX.lower_bound(p.x() - tol); it != byX.end() && it->first <= p.x() + tol; ++it) {
            if ((out.mesh.vertices[it->second] - p).cwiseAbs().maxCoeff() > tol) continue;
            pos = true;
            double err = 0;
            std::map<std::string, double> want;
            for (const auto& e : out.weights.influences(it->second)) want[out.joints[e.joint].name] += e.weight;
            for (const auto& [n, w] : want) err = std::max(err, std::abs(w - (got.count(n) ? got[n] : 0.0)));
            for (const auto& [n, w] : got) err = std::max(err, want.count(n) ? 0.0 : w);
            same = same || err < 1e-6;
        }
        unmatched += !pos;
        badWeights += pos && !same;
    }
    EXPECT_GT(back.mesh.vertexCount(), out.mesh.vertexCount() / 2);
    EXPECT_EQ(unmatched, 0u);
    EXPECT_EQ(badWeights, 0u);
}

TEST(Compose, ReplaceMergesTheJointsAndKeepsBothPreservedParts)
{
    REQUIRE_BCN();
    const Character& c = bcn();
    Character donor = c;
    donor.name = "donor";
    core::NullProgress progress;
    ComposeOperation op;
    op.operation = Operation::Replace;
    op.input = 0;
    op.joint = composer::findJoint(c, "B_Knee_Left");
    op.donorInput = 1;
    op.donorJoint = op.joint;
    const auto& r = cached("replace knee");
    const Character& out = r.character;
    composer::validateCharacter(out, "result");
    expectNormalised(out);
    // The donor is moved by the alignment (the same character: the identity, up to rounding).
    const auto& T = r.provenance.placement[1];
    EXPECT_LT((T - composer::Matrix4::Identity()).cwiseAbs().maxCoeff(), 1e-9);
    const std::vector<Character> placed{c, composer::transformCharacter(donor, T)};
    expectKeptExact(r, placed);
    EXPECT_GT(expectKeptWeightsExact(r, placed), 2000u);
    // Skeleton: exactly replaceSkeleton's (seed 4.2.1): merged knee, the donor's ankle and toe suffixed.
    expectTree(out.joints);
    const auto expected = composer::replaceSkeleton(c, op.joint, donor, op.donorJoint);
    ASSERT_EQ(out.joints.size(), expected.joints.size());
    for (std::size_t j = 0; j < out.joints.size(); ++j) {
        EXPECT_EQ(out.joints[j].name, expected.joints[j].name);
        EXPECT_EQ(out.joints[j].parent, expected.joints[j].parent);
        EXPECT_LT((out.joints[j].globalRest - expected.joints[j].globalRest).cwiseAbs().maxCoeff(), 1e-9);
    }
    // The receiver's ankle is removed, so the donor's keeps its name; the merged knee is the receiver's.
    const int ankle = composer::findJoint(out, "B_Ankle_Left");
    ASSERT_GE(ankle, 0);
    EXPECT_EQ(r.provenance.jointInput[std::size_t(ankle)], 1);
    EXPECT_EQ(r.provenance.jointInput[std::size_t(composer::findJoint(out, "B_Knee_Left"))], 0);
    // Both sides kept, one new surface stitched on both borders.
    std::set<int> keptInputs(r.provenance.faceInput.begin(), r.provenance.faceInput.begin() + long(r.provenance.keptFaces));
    EXPECT_EQ(keptInputs, (std::set<int>{0, 1}));
    EXPECT_EQ(r.statistics.operations[0].stitch.pairs, 2u);
    const auto e = edgeCounts(out.mesh, r.provenance.keptFaces);
    EXPECT_EQ(e.nonManifold, 0u);
    EXPECT_EQ(e.misoriented, 0u);
}

TEST(Compose, TwoOperationsAreJoinedAsIfPerformedSeparately)
{
    REQUIRE_BCN();
    const Character& c = bcn();
    core::NullProgress progress;
    const auto a = removeOp(c, "B_Knee_Left"), b = removeOp(c, "B_UpperArm_Left");
    const auto& ra = cached("B_Knee_Left");
    const auto& rb = cached("B_UpperArm_Left");
    const auto both = composer::compose({c}, {a, b}, {}, progress);
    // Kept faces: those both operations keep; new surfaces: each operation's own, unchanged.
    std::set<int> keptA(ra.provenance.sourceFace.begin(), ra.provenance.sourceFace.begin() + long(ra.provenance.keptFaces));
    std::set<int> keptB(rb.provenance.sourceFace.begin(), rb.provenance.sourceFace.begin() + long(rb.provenance.keptFaces));
    std::set<int> keptBoth(both.provenance.sourceFace.begin(),
                           both.provenance.sourceFace.begin() + long(both.provenance.keptFaces));
    std::set<int> intersection;
    for (int f : keptA)
        if (keptB.count(f)) intersection.insert(f);
    EXPECT_EQ(keptBoth, intersection);
    EXPECT_EQ(both.statistics.newTriangles, ra.statistics.newTriangles + rb.statistics.newTriangles);
    EXPECT_EQ(both.statistics.conflictVertices, 0u);
    EXPECT_EQ(both.character.joints.size(), c.joints.size() - 3 - 8);  // knee subtree 3, upper arm subtree 8
    expectTree(both.character.joints);
    expectNormalised(both.character);
    expectKeptExact(both, {c});
    const auto e = edgeCounts(both.character.mesh, both.provenance.keptFaces);
    EXPECT_EQ(e.nonManifold, 0u);
    EXPECT_EQ(e.border, 0u);
}

TEST(Compose, AnOperationInsideAPartCutAwayByAnotherChangesNothing)
{
    // Replace the knee with a copy's, and also remove the copy's right upper arm: the donor
    // keeps only its lower left leg (a detach), so the remove's new surface lies in the part
    // cut away and is dropped; the result is the single replace's, bit for bit.
    REQUIRE_BCN();
    const Character& c = bcn();
    core::NullProgress progress;
    ComposeOperation replace;
    replace.operation = Operation::Replace;
    replace.input = 0;
    replace.joint = composer::findJoint(c, "B_Knee_Left");
    replace.donorInput = 1;
    replace.donorJoint = replace.joint;
    ComposeOperation extra = removeOp(c, "B_UpperArm_Right");
    extra.input = 1;
    Character donor = c;
    donor.name = "donor";
    const auto& single = cached("replace knee");
    const auto queued = composer::compose({c, donor}, {replace, extra}, {}, progress);
    EXPECT_GT(queued.statistics.droppedNewTriangles, 100u);
    EXPECT_EQ(queued.statistics.conflictVertices, 0u);
    EXPECT_TRUE(queued.character == single.character);
}

TEST(Compose, RefusesBadQueuesClearly)
{
    REQUIRE_BCN();
    const Character& c = bcn();
    core::NullProgress progress;
    auto message = [&](std::vector<Character> in, std::vector<ComposeOperation> ops) -> std::string {
        try {
            composer::compose(std::move(in), ops, {}, progress);
        } catch (const core::UsageError& e) {
            return e.what();
        }
        return "(no UsageError)";
    };
    ComposeOperation root = removeOp(c, "B_Root_Pelvis_L");
    EXPECT_NE(message({c}, {root}).find("is a root"), std::string::npos);
    ComposeOperation leaf = removeOp(c, "B_Toe_Left");
    const std::string leafMessage = message({c}, {leaf});
    EXPECT_NE(leafMessage.find("is a leaf"), std::string::npos) << leafMessage;
    EXPECT_NE(leafMessage.find("B_Toe_Left"), std::string::npos) << leafMessage;
    ComposeOperation hard = removeOp(c, "B_Knee_Left");
    hard.hardness = 1.0;
    EXPECT_NE(message({c}, {hard}).find("hardness"), std::string::npos);
    // An input used by no operation, and two inputs not joined by a replace.
    EXPECT_NE(message({c, c}, {removeOp(c, "B_Knee_Left")}).find("takes part in no operation"), std::string::npos);
    ComposeOperation second = removeOp(c, "B_Knee_Left");
    second.input = 1;
    EXPECT_NE(message({c, c}, {removeOp(c, "B_Knee_Left"), second}).find("not connected"), std::string::npos);
    EXPECT_NE(message({c}, {}).find("no operation"), std::string::npos);
    // Nearest names for a misspelt joint.
    const auto near = composer::nearestJointNames(c, "B_Knee_Lft", 3);
    ASSERT_EQ(near.size(), 3u);
    EXPECT_EQ(near[0], "B_Knee_Left");
    // Cancel.
    core::NullProgress cancelled;
    cancelled.requestCancel();
    EXPECT_THROW(composer::compose({c}, {removeOp(c, "B_Knee_Left")}, {}, cancelled), core::Cancelled);
}

TEST(Compose, FabricationMeshOfTheComposedCharacterIsClosedAndManifold)
{
    REQUIRE_BCN();
    core::NullProgress progress;
    const auto& r = cached("B_UpperArm_Left");
    composer::FabricationParams fp;
    fp.voxelSize = 0.03;  // the character is about 1.9 x 0.6 x 0.4 units (diagonal 2.1)
    composer::FabricationReport rep;
    const core::Mesh m = composer::fabricationMesh(r.character.mesh, fp, progress, &rep);
    EXPECT_GT(rep.inputBorderEdges, 0u);  // the eyes and mouth of the input are open
    EXPECT_EQ(rep.borderEdges, 0u);
    EXPECT_EQ(rep.nonManifoldEdges, 0u);
    ASSERT_GT(m.faceCount(), 1000u);
    EXPECT_TRUE(m.isTriangleMesh());
    const auto e = edgeCounts(m);
    EXPECT_EQ(e.border, 0u);
    EXPECT_EQ(e.nonManifold, 0u);
    EXPECT_EQ(e.misoriented, 0u);
    // Its extent is the character's, within a voxel or two (the arm is gone on one side).
    const auto a = m.bounds(), b = r.character.mesh.bounds();
    EXPECT_LT((a.size() - b.size()).cwiseAbs().maxCoeff(), 3 * fp.voxelSize);
}

TEST(Compose, FabricationMeshUnitesOverlappingBoxesAndClosesHoles)
{
    // Two overlapping unit boxes (one face of the second missing): the union, closed, of the
    // known volume 1 + 1 - 0.5 = 1.5.
    core::Mesh a = test::boxMesh({0, 0, 0}, {1, 1, 1});
    const core::Mesh b = test::boxMesh({0.5, 0, 0}, {1.5, 1, 1});
    core::Mesh both = a;
    const core::Index offset = static_cast<core::Index>(both.vertexCount());
    for (const auto& p : b.vertices) both.addVertex(p);
    std::vector<core::Index> corners;
    for (std::size_t f = 0; f + 2 < b.faceCount(); ++f) {  // drop the last face(s): a hole
        corners.clear();
        for (core::Index v : b.face(f)) corners.push_back(v + offset);
        both.addFace(corners);
    }
    composer::FabricationParams fp;
    fp.voxelSize = 0.05;
    fp.components = "largest";
    core::NullProgress progress;
    composer::FabricationReport rep;
    const core::Mesh m = composer::fabricationMesh(both, fp, progress, &rep);
    EXPECT_EQ(rep.inputComponents, 2u);
    EXPECT_GT(rep.inputBorderEdges, 0u);
    EXPECT_EQ(rep.components, 1u);
    const auto e = edgeCounts(m);
    EXPECT_EQ(e.border, 0u);
    EXPECT_EQ(e.nonManifold, 0u);
    EXPECT_EQ(e.misoriented, 0u);
    double volume = 0;  // divergence theorem, outward triangles
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto t = m.face(f);
        volume += m.vertices[t[0]].dot(m.vertices[t[1]].cross(m.vertices[t[2]])) / 6.0;
    }
    // The re-mesh may move the surface by up to half a voxel: |dV| <= area (7) x voxel / 2.
    EXPECT_NEAR(volume, 1.5, 7 * fp.voxelSize / 2);
    composer::FabricationParams bad;
    bad.voxelSize = -1;
    EXPECT_THROW(composer::fabricationMesh(both, bad, progress), core::UsageError);
    EXPECT_THROW(composer::fabricationMesh(core::Mesh{}, fp, progress), core::InputError);
}
