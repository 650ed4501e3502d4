// Tests of composer::computeSelection (seed 4.2.2–4.2.3) on a synthetic rigged arm and a real character.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/character.hpp"
#include "fresa/composer/character_io.hpp"
#include "fresa/composer/selection.hpp"
#include "fresa/core/error.hpp"

#include "test_shapes.hpp"
#include "test_support.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>

using namespace fresa;
using composer::Character;
using composer::FaceClass;
using composer::Influence;
using composer::JointOperation;
using composer::Operation;
using composer::Selection;
using composer::SelectionParams;

namespace {

constexpr int kSegments = 24;
constexpr int kRings = 31;  // rings at z = 0, 1, ..., 30

core::Index ringVertex(int ring, int k) { return static_cast<core::Index>(ring * kSegments + (k % kSegments)); }
std::size_t bandFace(int band, int k) { return static_cast<std::size_t>(band * kSegments + k); }

/// Skinning weights of the arm at height z: shoulder up to z = 8, shoulder -> elbow over
/// 8..12, elbow up to 18, elbow -> wrist over 18..22, wrist above.
std::vector<Influence> armWeights(double z)
{
    auto ramp = [](double z0, double z1, double z) { return std::clamp((z - z0) / (z1 - z0), 0.0, 1.0); };
    if (z <= 12) return {{0, 1.0 - ramp(8, 12, z)}, {1, ramp(8, 12, z)}};
    return {{1, 1.0 - ramp(18, 22, z)}, {2, ramp(18, 22, z)}};
}

Eigen::Matrix4d translation(double x, double y, double z)
{
    Eigen::Affine3d t = Eigen::Affine3d::Identity();
    t.translate(Eigen::Vector3d(x, y, z));
    return t.matrix();
}

/// An open quad tube (radius 2, z in [0, 30], 24 sides, one ring per unit of z) with a
/// 3-joint chain shoulder (root, z = 0) -> elbow (z = 10) -> wrist (leaf, z = 20), weights
/// from armWeights. Faces: band b (between rings b and b+1) x side k is face 24 b + k.
Character makeArm()
{
    Character c;
    c.name = "arm";
    for (int i = 0; i < kRings; ++i)
        for (int k = 0; k < kSegments; ++k) {
            const double phi = 2 * std::numbers::pi * k / kSegments;
            c.mesh.addVertex({2 * std::cos(phi), 2 * std::sin(phi), double(i)});
        }
    for (int b = 0; b + 1 < kRings; ++b)
        for (int k = 0; k < kSegments; ++k)
            c.mesh.addQuad(ringVertex(b, k), ringVertex(b, k + 1), ringVertex(b + 1, k + 1), ringVertex(b + 1, k));
    const char* names[] = {"shoulder", "elbow", "wrist"};
    for (int j = 0; j < 3; ++j) {
        composer::Joint joint;
        joint.name = names[j];
        joint.parent = j - 1;
        joint.localRest = translation(0, 0, j == 0 ? 0.0 : 10.0);
        c.joints.push_back(joint);
    }
    composer::updateGlobalRest(c.joints);
    for (auto& j : c.joints) j.inverseBind = j.globalRest.inverse();
    for (const auto& p : c.mesh.vertices) c.weights.addVertex(armWeights(p.z()));
    composer::normaliseWeights(c.weights);
    return c;
}

/// Rebuilds the weights of `c` with `override(v)` where it returns a non-empty list.
template <class F>
void overrideWeights(Character& c, F override)
{
    composer::SkinWeights w;
    for (std::size_t v = 0; v < c.mesh.vertexCount(); ++v) {
        std::vector<Influence> in = override(v);
        if (in.empty()) in.assign(c.weights.influences(v).begin(), c.weights.influences(v).end());
        w.addVertex(in);
    }
    composer::normaliseWeights(w);
    c.weights = w;
}

Selection run(const Character& c, Operation op, double hardness = 0.0, SelectionParams params = {})
{
    params.hardness = hardness;
    core::NullProgress progress;
    return composer::computeSelection(c, {op, 1, composer::ReplaceRole::Receiver}, params, progress);
}

/// Height where the select value crosses 0.5 along the side k = 0, by linear interpolation.
double crossing(const Selection& s)
{
    for (int i = 0; i + 1 < kRings; ++i) {
        const double a = s.select[ringVertex(i, 0)] - 0.5, b = s.select[ringVertex(i + 1, 0)] - 0.5;
        if (a == 0) return i;
        if ((a < 0) != (b < 0)) return i + a / (a - b);
    }
    return NAN;
}

} // namespace

TEST(Selection, DetachAndRemoveSplitAtTheElbow)
{
    const Character arm = makeArm();
    const Selection det = run(arm, Operation::Detach);
    EXPECT_EQ(det.survivingJoints, (std::vector<std::uint8_t>{0, 1, 1}));
    // Eq. 4.1: w = share of elbow + wrist; the ramp 8..12 is linear along z, which the
    // uniform Laplacian leaves unchanged, so s = w there.
    for (int i = 0; i < kRings; ++i) {
        const double expected = std::clamp((i - 8) / 4.0, 0.0, 1.0);
        EXPECT_NEAR(det.weight[ringVertex(i, 3)], expected, 1e-12) << "ring " << i;
        EXPECT_NEAR(det.select[ringVertex(i, 3)], expected, 1e-12) << "ring " << i;
    }
    EXPECT_NEAR(crossing(det), 10.0, 1e-9);
    // Seed 4.2.3: bands 12..29 have all vertices at 1, bands 0..7 at 0.
    EXPECT_EQ(det.preservedFaces, 18u * kSegments);
    EXPECT_EQ(det.discardedFaces, 8u * kSegments);
    EXPECT_EQ(det.blendedFaces, 4u * kSegments);
    EXPECT_EQ(det.faceClass[bandFace(12, 0)], FaceClass::Preserved);
    EXPECT_EQ(det.faceClass[bandFace(11, 5)], FaceClass::Blended);
    EXPECT_EQ(det.faceClass[bandFace(7, 5)], FaceClass::Discarded);

    const Selection rem = run(arm, Operation::Remove);
    EXPECT_EQ(rem.survivingJoints, (std::vector<std::uint8_t>{1, 0, 0}));
    for (std::size_t v = 0; v < arm.mesh.vertexCount(); ++v) EXPECT_NEAR(rem.select[v], 1.0 - det.select[v], 1e-12);
    EXPECT_EQ(rem.preservedFaces, 8u * kSegments);
    EXPECT_EQ(rem.discardedFaces, 18u * kSegments);
    EXPECT_NEAR(crossing(rem), 10.0, 1e-9);

    // Replace = remove on the receiver, detach on the donor (seed 4.2.1).
    core::NullProgress progress;
    const Selection receiver =
        composer::computeSelection(arm, {Operation::Replace, 1, composer::ReplaceRole::Receiver}, {}, progress);
    const Selection donor =
        composer::computeSelection(arm, {Operation::Replace, 1, composer::ReplaceRole::Donor}, {}, progress);
    EXPECT_EQ(receiver.select, rem.select);
    EXPECT_EQ(donor.select, det.select);
    EXPECT_EQ(donor.faceClass, det.faceClass);
}

TEST(Selection, HardnessMovesTheCut)
{
    const Character arm = makeArm();
    // Eq. 4.2: h > 0 raises the select values, so more of the kept side survives: a detach
    // cut moves toward the shoulder, a remove cut toward the wrist; h < 0 the other way.
    const double d0 = crossing(run(arm, Operation::Detach, 0.0));
    const double dHard = crossing(run(arm, Operation::Detach, 0.5));
    const double dSoft = crossing(run(arm, Operation::Detach, -0.5));
    EXPECT_LT(dHard, d0 - 0.5);
    EXPECT_GT(dSoft, d0 + 0.5);
    EXPECT_LT(crossing(run(arm, Operation::Remove, -0.5)), 10.0 - 0.5);
    EXPECT_GT(crossing(run(arm, Operation::Remove, 0.5)), 10.0 + 0.5);
    // The exact mapping: o = 0.75, s = w^(1/3); o = 0.25, s = w^3.
    EXPECT_NEAR(run(arm, Operation::Detach, 0.5).select[ringVertex(9, 0)], std::cbrt(0.25), 1e-12);
    EXPECT_NEAR(run(arm, Operation::Detach, -0.5).select[ringVertex(11, 0)], 0.75 * 0.75 * 0.75, 1e-12);
    // The values at 0 and 1 do not move, so neither do the preserved and discarded faces.
    EXPECT_EQ(run(arm, Operation::Detach, 0.9).preservedFaces, 18u * kSegments);
}

TEST(Selection, SmoothingTouchesOnlyTheIntermediateValues)
{
    Character arm = makeArm();
    // Jagged ramp: alternate sides get +-0.1 of elbow weight in rings 9..11.
    overrideWeights(arm, [&](std::size_t v) -> std::vector<Influence> {
        const int ring = int(v) / kSegments, k = int(v) % kSegments;
        if (ring < 9 || ring > 11) return {};
        const double e = (ring - 8) / 4.0 + (k % 2 ? 0.1 : -0.1);
        return {{0, 1 - e}, {1, e}};
    });
    SelectionParams none;
    none.smoothingIterations = 0;
    const Selection raw = run(arm, Operation::Detach, 0.0, none);
    const Selection smooth = run(arm, Operation::Detach);
    EXPECT_EQ(raw.smoothedWeight, raw.weight);
    auto jaggedness = [](const std::vector<double>& w) {
        double sum = 0;
        for (int i = 9; i <= 11; ++i)
            for (int k = 0; k < kSegments; ++k) sum += std::abs(w[ringVertex(i, k)] - w[ringVertex(i, k + 1)]);
        return sum;
    };
    EXPECT_LT(jaggedness(smooth.smoothedWeight), 0.1 * jaggedness(raw.weight));
    for (std::size_t v = 0; v < arm.mesh.vertexCount(); ++v) {
        const double w = smooth.weight[v];
        if (w <= 0.01 || w >= 0.99) {
            EXPECT_EQ(smooth.smoothedWeight[v], w) << v;  // held fixed
        }
        EXPECT_GE(smooth.select[v], 0.0);
        EXPECT_LE(smooth.select[v], 1.0);
    }
}

TEST(Selection, RigidComponentIsKeptOrDiscardedWhole)
{
    Character arm = makeArm();
    // A separate small box (a bracelet) at the elbow, weighted 0.9 / 0.35 to the elbow.
    const core::Mesh box = test::boxMesh(core::Vec3(2.5, -0.5, 9.5), core::Vec3(3.5, 0.5, 10.5));
    const auto offset = static_cast<core::Index>(arm.mesh.vertexCount());
    const std::size_t firstBoxFace = arm.mesh.faceCount();
    for (const auto& p : box.vertices) arm.mesh.addVertex(p);
    for (std::size_t f = 0; f < box.faceCount(); ++f) {
        std::vector<core::Index> idx(box.face(f).begin(), box.face(f).end());
        for (auto& i : idx) i += offset;
        arm.mesh.addFace(idx);
    }
    // One row per arm vertex already; append the box rows.
    composer::SkinWeights w;
    for (std::size_t v = 0; v < offset; ++v) w.addVertex(arm.weights.influences(v));
    for (int i = 0; i < 8; ++i) {
        const double e = i < 4 ? 0.9 : 0.35;
        const std::vector<Influence> in{{0, 1 - e}, {1, e}};
        w.addVertex(in);
    }
    arm.weights = w;
    composer::validateCharacter(arm, "arm with bracelet");

    auto boxFaces = [&](const Selection& s) {
        std::vector<FaceClass> out(s.faceClass.begin() + std::ptrdiff_t(firstBoxFace), s.faceClass.end());
        return out;
    };
    const Selection kept = run(arm, Operation::Detach);
    ASSERT_EQ(kept.components.size(), 2u);
    EXPECT_TRUE(kept.components[1].rigid);  // 1 - 0.8 <= 0.35 and 0.9 >= 0.8 (eq. 4.3)
    EXPECT_NEAR(kept.components[1].meanSelect, 0.625, 1e-12);  // smoothing keeps a regular graph's mean
    EXPECT_TRUE(kept.components[1].kept);
    EXPECT_FALSE(kept.components[0].rigid);  // the arm spans w = 0..1
    for (std::size_t v = offset; v < arm.mesh.vertexCount(); ++v) EXPECT_EQ(kept.select[v], 1.0);
    EXPECT_EQ(boxFaces(kept), std::vector<FaceClass>(6, FaceClass::Preserved));

    // A low hardness pushes the mean below 0.5 (0.625^9): the bracelet goes whole (Fig. 4.12).
    const Selection dropped = run(arm, Operation::Detach, -0.8);
    EXPECT_TRUE(dropped.components[1].rigid);
    EXPECT_FALSE(dropped.components[1].kept);
    EXPECT_EQ(boxFaces(dropped), std::vector<FaceClass>(6, FaceClass::Discarded));

    // Without the rule the bracelet would be blended.
    SelectionParams noRigid;
    noRigid.rigidComponents = false;
    EXPECT_EQ(boxFaces(run(arm, Operation::Detach, 0.0, noRigid)), std::vector<FaceClass>(6, FaceClass::Blended));
    // In a remove its w is 0.1 / 0.65: w_min < 1 - r, not rigid (eq. 4.3 is not symmetric).
    const Selection rem = run(arm, Operation::Remove);
    EXPECT_FALSE(rem.components[1].rigid);
    EXPECT_EQ(boxFaces(rem), std::vector<FaceClass>(6, FaceClass::Blended));
}

TEST(Selection, OpeningRemovesIslandsClosingFillsHoles)
{
    Character arm = makeArm();
    // Island: the quad of band 9, side 0, has its 4 corners at w = 1 amid the ramp (band
    // 11 would touch the preserved part: a one-face spur, which a 1-step opening keeps).
    // Hole: vertex (ring 20, side 5) drops to w = 0.5 amid the preserved part.
    overrideWeights(arm, [&](std::size_t v) -> std::vector<Influence> {
        const int ring = int(v) / kSegments, k = int(v) % kSegments;
        if ((ring == 9 || ring == 10) && (k == 0 || k == 1)) return {{1, 1.0}};
        if (ring == 20 && k == 5) return {{0, 0.5}, {1, 0.5}};
        return {};
    });
    const Selection s = run(arm, Operation::Detach);
    EXPECT_EQ(s.rawFaceClass[bandFace(9, 0)], FaceClass::Preserved);
    EXPECT_EQ(s.faceClass[bandFace(9, 0)], FaceClass::Blended);
    for (const std::size_t f : {bandFace(19, 4), bandFace(19, 5), bandFace(20, 4), bandFace(20, 5)}) {
        EXPECT_EQ(s.rawFaceClass[f], FaceClass::Blended) << f;
        EXPECT_EQ(s.faceClass[f], FaceClass::Preserved) << f;
    }
    EXPECT_EQ(s.preservedFaces, 18u * kSegments);
    SelectionParams noMorphology;
    noMorphology.morphologyIterations = 0;
    const Selection r = run(arm, Operation::Detach, 0.0, noMorphology);
    EXPECT_EQ(r.faceClass, r.rawFaceClass);
    EXPECT_EQ(r.faceClass[bandFace(9, 0)], FaceClass::Preserved);
}

TEST(Selection, MorphologyOnAGrid)
{
    // 5 x 5 quads: opening drops a lone face, closing fills a one-face hole.
    core::Mesh grid;
    for (int y = 0; y <= 5; ++y)
        for (int x = 0; x <= 5; ++x) grid.addVertex({double(x), double(y), 0});
    auto vid = [](int x, int y) { return static_cast<core::Index>(y * 6 + x); };
    for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 5; ++x) grid.addQuad(vid(x, y), vid(x + 1, y), vid(x + 1, y + 1), vid(x, y + 1));
    const composer::FaceAdjacency adj = composer::faceAdjacency(grid);
    EXPECT_EQ(adj.of(12).size(), 4u);  // the centre face
    EXPECT_EQ(adj.of(0).size(), 2u);   // a corner face
    std::vector<std::uint8_t> lone(25, 0);
    lone[12] = 1;
    composer::openFaces(adj, lone, 1);
    EXPECT_EQ(lone, std::vector<std::uint8_t>(25, 0));
    std::vector<std::uint8_t> holed(25, 1);
    holed[12] = 0;
    composer::closeFaces(adj, holed, 1);
    EXPECT_EQ(holed, std::vector<std::uint8_t>(25, 1));
    std::vector<std::uint8_t> half(25, 0);  // rows 0..2 set: opening keeps a 3-wide block
    for (int f = 0; f < 15; ++f) half[f] = 1;
    auto opened = half;
    composer::openFaces(adj, opened, 1);
    EXPECT_EQ(opened, half);
}

TEST(Selection, ErrorsNameTheJoint)
{
    const Character arm = makeArm();
    core::NullProgress progress;
    auto message = [&](const JointOperation& op, const SelectionParams& p) -> std::string {
        try {
            composer::computeSelection(arm, op, p, progress);
        } catch (const core::UsageError& e) {
            return e.what();
        }
        return "no UsageError";
    };
    EXPECT_NE(message({Operation::Remove, 0}, {}).find("shoulder"), std::string::npos);
    EXPECT_NE(message({Operation::Remove, 0}, {}).find("root"), std::string::npos);
    EXPECT_NE(message({Operation::Detach, 2}, {}).find("wrist"), std::string::npos);
    EXPECT_NE(message({Operation::Detach, 2}, {}).find("leaf"), std::string::npos);
    EXPECT_NE(message({Operation::Detach, 3}, {}).find("out of range"), std::string::npos);
    EXPECT_NE(message({Operation::Detach, -1}, {}).find("out of range"), std::string::npos);
    SelectionParams hard;
    hard.hardness = 1.0;
    EXPECT_NE(message({Operation::Detach, 1}, hard).find("hardness"), std::string::npos);
    SelectionParams badT;
    badT.threshold = 0.2;
    EXPECT_NE(message({Operation::Detach, 1}, badT).find("threshold"), std::string::npos);

    Character bare = arm;
    bare.weights = {};
    EXPECT_THROW(composer::computeSelection(bare, {Operation::Detach, 1}, {}, progress), core::InputError);
    core::NullProgress cancelled;
    cancelled.requestCancel();
    EXPECT_THROW(composer::computeSelection(arm, {Operation::Detach, 1}, {}, cancelled), core::Cancelled);
    // The table names every field with the seed's defaults.
    const auto& table = composer::selectionParamTable();
    EXPECT_EQ(table.get(SelectionParams{}, "threshold"), "0.99");
    EXPECT_EQ(table.get(SelectionParams{}, "rigidity"), "0.8");
    EXPECT_EQ(table.get(SelectionParams{}, "hardness"), "0");
}

class SelectionOnModels : public ::testing::TestWithParam<const char*> {};

/// Rigged models of the Debian package assimp-testmodels (../shared/data has no rigged one).
INSTANTIATE_TEST_SUITE_P(Assimp, SelectionOnModels,
                         ::testing::Values("FBX/animation_with_skeleton.fbx", "X/BCN_Epileptic.X"));

TEST_P(SelectionOnModels, DetachAndRemoveKeepComplementaryParts)
{
    const std::filesystem::path path = std::filesystem::path("/usr/share/assimp/models") / GetParam();
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent (install assimp-testmodels)";
    const Character c = composer::loadCharacter(path);
    // The inner joint whose subtree holds the most balanced share of the vertices.
    int best = -1;
    std::size_t bestBalance = 0;
    const auto children = composer::jointChildren(c.joints);
    for (int j = 0; j < int(c.joints.size()); ++j) {
        if (c.joints[j].parent < 0 || children[j].empty()) continue;
        const auto k = composer::survivingJoints(c, {Operation::Detach, j});
        std::size_t in = 0;
        for (std::size_t v = 0; v < c.weights.vertexCount(); ++v) {
            double w = 0;
            for (const Influence& i : c.weights.influences(v)) w += k[i.joint] ? i.weight : 0.0;
            in += w > 0.5;
        }
        const std::size_t balance = std::min(in, c.weights.vertexCount() - in);
        if (balance > bestBalance) best = j, bestBalance = balance;
    }
    ASSERT_GE(best, 0);
    core::NullProgress progress;
    const Selection det = composer::computeSelection(c, {Operation::Detach, best}, {}, progress);
    const Selection rem = composer::computeSelection(c, {Operation::Remove, best}, {}, progress);
    std::cout << "    " << path.filename().string() << ": joint '" << c.joints[best].name << "', "
              << c.mesh.faceCount() << " faces; detach " << det.preservedFaces << "/" << det.blendedFaces << "/"
              << det.discardedFaces << ", remove " << rem.preservedFaces << "/" << rem.blendedFaces << "/"
              << rem.discardedFaces << " (preserved/blended/discarded), " << det.components.size()
              << " components (" << std::count_if(det.components.begin(), det.components.end(), [](const auto& k) { return k.rigid; })
              << " rigid)\n";
    const std::size_t F = c.mesh.faceCount();
    EXPECT_EQ(det.preservedFaces + det.blendedFaces + det.discardedFaces, F);
    EXPECT_GT(det.preservedFaces, 0u);
    EXPECT_GT(rem.preservedFaces, 0u);
    std::size_t both = 0;
    for (std::size_t f = 0; f < F; ++f)
        both += det.faceClass[f] == FaceClass::Preserved && rem.faceClass[f] == FaceClass::Preserved;
    EXPECT_LT(both, F / 100 + 1);  // the two operations keep complementary parts
    for (std::size_t v = 0; v < c.mesh.vertexCount(); ++v) {
        ASSERT_GE(det.select[v], 0.0);
        ASSERT_LE(det.select[v], 1.0);
        EXPECT_NEAR(det.weight[v] + rem.weight[v], c.weights.influences(v).empty() ? 0.0 : 1.0, 1e-9);
    }
    // Deterministic.
    EXPECT_EQ(composer::computeSelection(c, {Operation::Detach, best}, {}, progress).select, det.select);
}
