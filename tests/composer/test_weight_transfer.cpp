// Tests of composer::transferSkinWeights (seed 4.2.6, eqs. 4.13–4.14) on rigged tubes and a small skeleton.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "blend_input_support.hpp"
#include "fresa/composer/weight_transfer.hpp"
#include "fresa/core/error.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

using namespace fresa;
using composer::BlendField;
using composer::BlendInput;
using composer::Character;
using composer::FaceClass;
using composer::Influence;
using composer::Joint;
using composer::Operation;
using composer::ResultSkeleton;
using composer::VertexSource;
using composer::WeightTransferParams;

namespace {

constexpr int kSegments = 24;
constexpr int kRings = 31;  // rings at z = 0, 1, ..., 30

double ramp(double z0, double z1, double z) { return std::clamp((z - z0) / (z1 - z0), 0.0, 1.0); }

Joint joint(const std::string& name, int parent, const core::Vec3& at)
{
    Joint j;
    j.name = name;
    j.parent = parent;
    j.globalRest = Eigen::Affine3d(Eigen::Translation3d(at)).matrix();
    return j;
}

/// Fills localRest and inverseBind from globalRest.
void finishJoints(std::vector<Joint>& joints)
{
    for (auto& j : joints) {
        j.localRest =
            j.parent < 0 ? j.globalRest : Eigen::Matrix4d(joints[j.parent].globalRest.inverse() * j.globalRest);
        j.inverseBind = j.globalRest.inverse();
    }
}

/// Open quad tube of radius r along z in [0, 30] with a chain of four joints at z = 0, 10,
/// 20, 30 (names prefix0..prefix3) and the weights weights(z) per vertex.
template <class Weights>
Character tube(const std::string& name, double r, Weights weights)
{
    Character c;
    c.name = name;
    for (int i = 0; i < kRings; ++i)
        for (int k = 0; k < kSegments; ++k) {
            const double phi = 2 * std::numbers::pi * k / kSegments;
            c.mesh.addVertex({r * std::cos(phi), r * std::sin(phi), double(i)});
        }
    auto v = [](int ring, int k) { return static_cast<core::Index>(ring * kSegments + (k % kSegments)); };
    for (int b = 0; b + 1 < kRings; ++b)
        for (int k = 0; k < kSegments; ++k) c.mesh.addQuad(v(b, k), v(b, k + 1), v(b + 1, k + 1), v(b + 1, k));
    for (int j = 0; j < 4; ++j) c.joints.push_back(joint(name + std::to_string(j), j - 1, {0, 0, 10.0 * j}));
    finishJoints(c.joints);
    for (const auto& p : c.mesh.vertices) {
        std::vector<Influence> row;
        const std::array<double, 4> w = weights(p.z());
        for (std::uint32_t j = 0; j < 4; ++j)
            if (w[j] > 0) row.push_back({j, w[j]});
        c.weights.addVertex(row);
    }
    composer::normaliseWeights(c.weights);
    return c;
}

// The receiver keeps joint 0 below z = 8 and loses the subtree of joint 1 (a Remove at 1);
// the donor keeps the subtree of its joint 1 above z = 12 (a Detach at 1). rho = ramp(8, 12).
// Receiver: W(0) = 1 - rho, W(1) = W(2) = rho / 2. Donor: W(0) = 1 - rho, W(1) = 0.6 rho -
// 0.5 sigma, W(2) = 0.4 rho + 0.3 sigma, W(3) = 0.2 sigma, sigma = ramp(16, 24) (irregular
// values above z = 16 for the exact-copy check).
Character receiverTube()
{
    return tube("r", 2.0, [](double z) {
        const double rho = ramp(8, 12, z);
        return std::array<double, 4>{1 - rho, 0.5 * rho, 0.5 * rho, 0.0};
    });
}
Character donorTube()
{
    return tube("d", 2.5, [](double z) {
        const double rho = ramp(8, 12, z), sigma = ramp(16, 24, z);
        return std::array<double, 4>{1 - rho, 0.6 * rho - 0.5 * sigma, 0.4 * rho + 0.3 * sigma, 0.2 * sigma};
    });
}

/// BlendInput with the select values s(z) given and face classes by the seed's rule.
template <class Select>
BlendInput blendInput(const Character& c, Select s)
{
    BlendInput in;
    in.mesh = c.mesh;
    composer_test::selectByHeight(in, s);
    return in;
}

/// The coaxial replace: skeleton, complete mappings and field (built once: ~0.2 s).
struct TubeReplace {
    Character receiver = receiverTube();
    Character donor = donorTube();
    ResultSkeleton skeleton;
    std::array<std::vector<int>, 2> gamma;
    std::vector<const Character*> inputs;
    std::unique_ptr<BlendField> field;

    TubeReplace()
    {
        skeleton = composer::replaceSkeleton(receiver, 1, donor, 1);
        inputs = {&receiver, &donor};
        gamma = composer::completeMappings(skeleton, inputs);
        core::NullProgress progress;
        field = std::make_unique<BlendField>(
            std::vector<BlendInput>{blendInput(receiver, [](double z) { return 1.0 - ramp(8, 12, z); }),
                                    blendInput(donor, [](double z) { return ramp(8, 12, z); })},
            Operation::Replace, composer::BlendFieldParams{}, progress);
    }
};

const TubeReplace& tubeReplace()
{
    static const TubeReplace r;
    return r;
}

/// Result weights of one vertex as joint -> weight.
std::map<std::uint32_t, double> rowOf(const composer::SkinWeights& w, std::size_t v)
{
    std::map<std::uint32_t, double> m;
    for (const Influence& in : w.influences(v)) m[in.joint] += in.weight;
    return m;
}

/// Every row non-empty, at most `cap` entries, finite positive weights on valid joints,
/// sorted by decreasing weight, sum 1 within 1e-12.
void expectNormalised(const composer::SkinWeights& w, std::size_t joints, std::size_t cap = 4)
{
    for (std::size_t v = 0; v < w.vertexCount(); ++v) {
        const auto row = w.influences(v);
        ASSERT_FALSE(row.empty()) << "vertex " << v;
        ASSERT_LE(row.size(), cap) << "vertex " << v;
        double sum = 0;
        for (std::size_t k = 0; k < row.size(); ++k) {
            ASSERT_TRUE(std::isfinite(row[k].weight)) << "vertex " << v;
            ASSERT_GT(row[k].weight, 0.0) << "vertex " << v;
            ASSERT_LT(row[k].joint, joints) << "vertex " << v;
            if (k) {
                ASSERT_GE(row[k - 1].weight, row[k].weight) << "vertex " << v;
            }
            sum += row[k].weight;
        }
        ASSERT_NEAR(sum, 1.0, 1e-12) << "vertex " << v;
    }
}

/// The final mesh of a Replace before stitching: the preserved faces of both inputs and the
/// blend surface, each vertex tagged.
struct Composed {
    core::Mesh mesh;
    std::vector<VertexSource> sources;
    std::size_t preserved = 0;
};

Composed compose(const std::vector<BlendInput>& inputs, const composer::BlendSurface& surface)
{
    Composed out;
    std::vector<core::Index> face;
    for (std::size_t i = 0; i < inputs.size(); ++i) {
        const BlendInput& in = inputs[i];
        std::vector<std::int64_t> remap(in.mesh.vertexCount(), -1);
        for (std::size_t f = 0; f < in.mesh.faceCount(); ++f) {
            if (in.faceClass[f] != FaceClass::Preserved) continue;
            face.clear();
            for (core::Index v : in.mesh.face(f)) {
                if (remap[v] < 0) {
                    remap[v] = out.mesh.addVertex(in.mesh.vertices[v]);
                    out.sources.push_back(VertexSource::preserved(int(i), v));
                    ++out.preserved;
                }
                face.push_back(core::Index(remap[v]));
            }
            out.mesh.addFace(face);
        }
    }
    const core::Index offset = core::Index(out.mesh.vertexCount());
    for (const auto& p : surface.surface.vertices) {
        out.mesh.addVertex(p);
        out.sources.push_back(VertexSource::created());
    }
    for (std::size_t f = 0; f < surface.surface.faceCount(); ++f) {
        face.clear();
        for (core::Index v : surface.surface.face(f)) face.push_back(v + offset);
        out.mesh.addFace(face);
    }
    return out;
}

/// Expected result weights of the tube replace at height z by eq. 4.13 with S1 = 1 - rho,
/// S2 = rho and the threshold cases, result joints: 0 (receiver 0 / donor 0), 1 (merged),
/// 2 (donor 2 / receiver 2), 3 (donor 3 / receiver 3). Below z = 16 only.
std::map<std::uint32_t, double> expectedBlend(double z, double t = 0.99)
{
    const double rho = ramp(8, 12, z), S1 = 1 - rho, S2 = rho;
    double c1, c2;
    if (S1 >= t && S2 < t) c1 = 1, c2 = 0;
    else if (S1 < t && S2 >= t) c1 = 0, c2 = 1;
    else c1 = S1 / (S1 + S2), c2 = S2 / (S1 + S2);
    std::map<std::uint32_t, double> m;
    m[0] = 1 - rho;
    m[1] = c1 * 0.5 * rho + c2 * 0.6 * rho;
    m[2] = c1 * 0.5 * rho + c2 * 0.4 * rho;
    return m;
}

void expectRowNear(const std::map<std::uint32_t, double>& got, const std::map<std::uint32_t, double>& want, double tol,
                   const std::string& where)
{
    for (const auto& [j, w] : want) {
        const auto it = got.find(j);
        EXPECT_NEAR(it == got.end() ? 0.0 : it->second, w, tol) << where << " joint " << j;
    }
    for (const auto& [j, w] : got)
        if (!want.count(j)) {
            EXPECT_NEAR(w, 0.0, tol) << where << " unexpected joint " << j;
        }
}

/// root(0) -> spine(1) -> shoulder(2) -> elbow(3) -> wrist(4); root -> leg(5) -> foot(6),
/// with one vertex per row of `rows` (positions along x, no faces).
Character body(const std::vector<std::vector<Influence>>& rows)
{
    Character c;
    c.name = "body";
    c.joints = {joint("root", -1, {0, 0, 10}), joint("spine", 0, {0, 0, 15}), joint("shoulder", 1, {2, 0, 19}),
                joint("elbow", 2, {5, 0, 19}),  joint("wrist", 3, {8, 0, 19}), joint("leg", 0, {1, 0, 5}),
                joint("foot", 5, {1, 0, 0})};
    finishJoints(c.joints);
    for (std::size_t v = 0; v < rows.size(); ++v) {
        c.mesh.addVertex({double(v), 0, 0});
        c.weights.addVertex(rows[v]);
    }
    return c;
}

/// Transfer of every vertex of a one-input operation, all preserved.
composer::WeightTransferResult transferAllPreserved(const Character& c, const ResultSkeleton& skeleton,
                                                    const WeightTransferParams& params = {})
{
    const std::vector<const Character*> inputs{&c};
    const auto gamma = composer::completeMappings(skeleton, inputs);
    std::vector<VertexSource> sources;
    for (std::size_t v = 0; v < c.mesh.vertexCount(); ++v)
        sources.push_back(VertexSource::preserved(0, core::Index(v)));
    core::NullProgress progress;
    return composer::transferSkinWeights(skeleton, gamma, inputs, c.mesh, sources, nullptr, params, progress);
}

} // namespace

TEST(WeightTransfer, TubeReplaceMappingsAreTheChains)
{
    const auto& r = tubeReplace();
    // Result joints: r0, merged (r1 / d1), d2, d3. The heuristic matches the donor's joints with
    // the receiver's removed ones and the receiver's root with the donor's.
    ASSERT_EQ(r.skeleton.joints.size(), 4u);
    EXPECT_EQ(r.skeleton.mapping[0], (std::vector<int>{0, 1, -1, -1}));
    EXPECT_EQ(r.skeleton.mapping[1], (std::vector<int>{-1, 1, 2, 3}));
    EXPECT_EQ(r.gamma[0], (std::vector<int>{0, 1, 2, 3}));
    EXPECT_EQ(r.gamma[1], (std::vector<int>{0, 1, 2, 3}));
    // No leaf of the result comes from an inner joint: every joint keeps its weight.
    const auto targets = composer::weightTargets(r.skeleton, r.inputs, true);
    EXPECT_EQ(targets, (std::vector<int>{0, 1, 2, 3}));
}

TEST(WeightTransfer, NewVerticesBlendByTheSelectValues)
{
    const auto& r = tubeReplace();
    // New vertices between the two walls (radius 2.25) at known heights: S1 = 1 - rho,
    // S2 = rho; z = 8.02 and 11.98 hit the threshold cases (one input only).
    core::Mesh mesh;
    const std::vector<double> heights{8.02, 8.5, 9.25, 10.0, 10.75, 11.5, 11.98};
    for (std::size_t i = 0; i < heights.size(); ++i) {
        const double phi = 0.37 + 0.9 * double(i);
        mesh.addVertex({2.25 * std::cos(phi), 2.25 * std::sin(phi), heights[i]});
    }
    const std::vector<VertexSource> sources(mesh.vertexCount(), VertexSource::created());
    core::NullProgress progress;
    const auto out = composer::transferSkinWeights(r.skeleton, r.gamma, r.inputs, mesh, sources, r.field.get(), {},
                                                   progress);
    ASSERT_EQ(out.weights.vertexCount(), heights.size());
    expectNormalised(out.weights, 4);
    for (std::size_t v = 0; v < heights.size(); ++v)
        expectRowNear(rowOf(out.weights, v), expectedBlend(heights[v]), 1e-9, "z = " + std::to_string(heights[v]));
    EXPECT_EQ(out.stats.blended, heights.size());
    EXPECT_EQ(out.stats.blendedBoth, heights.size() - 2);  // 8.02 and 11.98 take one input
    EXPECT_EQ(out.stats.noOrigin, 0u);
    // A lower threshold widens the one-input cases: at z = 8.5 (S1 = 0.875 >= 0.8) only the receiver.
    WeightTransferParams params;
    params.threshold = 0.8;
    const auto low = composer::transferSkinWeights(r.skeleton, r.gamma, r.inputs, mesh, sources, r.field.get(), params,
                                                   progress);
    expectRowNear(rowOf(low.weights, 1), expectedBlend(8.5, 0.8), 1e-9, "t = 0.8, z = 8.5");
    EXPECT_NEAR(rowOf(low.weights, 1)[1], 0.5 * 0.125, 1e-9);
}

TEST(WeightTransfer, PreservedVerticesAreCopiedExactly)
{
    const auto& r = tubeReplace();
    // Receiver vertices below z = 6 and donor vertices above z = 14 (irregular values above 16).
    core::Mesh mesh;
    std::vector<VertexSource> sources;
    for (int i = 0; i < 2; ++i) {
        const Character& c = i == 0 ? r.receiver : r.donor;
        for (std::size_t v = 0; v < c.mesh.vertexCount(); ++v) {
            const double z = c.mesh.vertices[v].z();
            if (i == 0 ? z > 6 : z < 14) continue;
            mesh.addVertex(c.mesh.vertices[v]);
            sources.push_back(VertexSource::preserved(i, core::Index(v)));
        }
    }
    core::NullProgress progress;
    const auto out = composer::transferSkinWeights(r.skeleton, r.gamma, r.inputs, mesh, sources, nullptr, {}, progress);
    ASSERT_EQ(out.weights.vertexCount(), mesh.vertexCount());
    // gamma is the identity on the joint indices of both tubes here, so the rows are equal
    // entry by entry, bit for bit.
    for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
        const Character& c = sources[v].input == 0 ? r.receiver : r.donor;
        const auto want = c.weights.influences(sources[v].vertex);
        const auto got = out.weights.influences(v);
        ASSERT_EQ(got.size(), want.size()) << "vertex " << v;
        for (std::size_t k = 0; k < got.size(); ++k) {
            EXPECT_EQ(got[k].joint, want[k].joint) << "vertex " << v;
            EXPECT_EQ(got[k].weight, want[k].weight) << "vertex " << v;
        }
    }
    EXPECT_EQ(out.stats.copied, mesh.vertexCount());
    EXPECT_EQ(out.stats.copiedExactly, mesh.vertexCount());
    EXPECT_EQ(out.stats.blended, 0u);
    EXPECT_EQ(out.stats.renormalised, 0u);
    expectNormalised(out.weights, 4);
}

TEST(WeightTransfer, RealisticTubeReplaceThroughTheBlendField)
{
    // The pipeline of seed 4.2: select values from the weights (computeSelection), the fields,
    // the blend surface, then the weights on the preserved parts and the blend surface.
    const Character receiver = receiverTube(), donor = donorTube();
    core::NullProgress progress;
    const auto selR = composer::computeSelection(receiver, {Operation::Replace, 1, composer::ReplaceRole::Receiver}, {},
                                                 progress);
    const auto selD =
        composer::computeSelection(donor, {Operation::Replace, 1, composer::ReplaceRole::Donor}, {}, progress);
    std::vector<BlendInput> blendInputs{{receiver.mesh, selR.select, selR.faceClass},
                                        {donor.mesh, selD.select, selD.faceClass}};
    const BlendField field(blendInputs, Operation::Replace, {}, progress);
    const auto surface = composer::extractBlendSurface(field, progress);
    ASSERT_GT(surface.surface.vertexCount(), 100u);
    const Composed composed = compose(blendInputs, surface);

    const auto skeleton = composer::replaceSkeleton(receiver, 1, donor, 1);
    const std::vector<const Character*> inputs{&receiver, &donor};
    const auto gamma = composer::completeMappings(skeleton, inputs);
    const auto out = composer::transferSkinWeights(skeleton, gamma, inputs, composed.mesh, composed.sources, &field, {},
                                                   progress);
    ASSERT_EQ(out.weights.vertexCount(), composed.mesh.vertexCount());
    expectNormalised(out.weights, skeleton.joints.size());
    EXPECT_EQ(out.stats.copied, composed.preserved);
    EXPECT_EQ(out.stats.copiedExactly, composed.preserved);
    EXPECT_EQ(out.stats.blended, surface.surface.vertexCount());
    EXPECT_EQ(out.stats.noOrigin + out.stats.noWeights, 0u);
    EXPECT_GT(out.stats.blendedBoth, surface.surface.vertexCount() / 2);
    // The linear select ramp survives the smoothing (it is harmonic on the tube), so the
    // blend region follows eq. 4.13 with S1 = 1 - rho, S2 = rho.
    std::size_t checked = 0;
    double worst = 0;
    for (std::size_t v = composed.preserved; v < composed.mesh.vertexCount(); ++v) {
        const double z = composed.mesh.vertices[v].z();
        if (z < 8.2 || z > 11.8) continue;
        const auto got = rowOf(out.weights, v);
        for (const auto& [j, w] : expectedBlend(z))
            worst = std::max(worst, std::abs((got.count(j) ? got.at(j) : 0.0) - w));
        ++checked;
    }
    EXPECT_GT(checked, 100u);
    EXPECT_LT(worst, 1e-6);
    // Across the seams the weights agree: the blend vertices next to the preserved rings take
    // the weights of those rings (receiver z = 8: joint 0 only; donor z = 12: 0.6 / 0.4).
    for (std::size_t v = composed.preserved; v < composed.mesh.vertexCount(); ++v) {
        const double z = composed.mesh.vertices[v].z();
        auto got = rowOf(out.weights, v);
        if (z < 8.0) {
            EXPECT_NEAR(got[0], 1.0, 1e-9) << "z = " << z;
        }
        if (z > 12.0) {
            EXPECT_NEAR(got[1], 0.6, 1e-9) << "z = " << z;
            EXPECT_NEAR(got[2], 0.4, 1e-9) << "z = " << z;
        }
    }
    // Determinism: a second run, on one thread, gives the same weights bit for bit.
    tbb::global_control oneThread(tbb::global_control::max_allowed_parallelism, 1);
    const auto again = composer::transferSkinWeights(skeleton, gamma, inputs, composed.mesh, composed.sources, &field,
                                                     {}, progress);
    EXPECT_TRUE(again.weights == out.weights);
}

TEST(WeightTransfer, RemovedJointsGoToTheNearestAncestorAndNewLeavesToTheirParent)
{
    // Remove at the elbow: the elbow and the wrist are lost, the shoulder becomes a leaf of the
    // result although it had a child (seed 4.2.6: its weight goes to its parent, the spine).
    const Character c = body({{{2, 0.4}, {3, 0.3}, {5, 0.2}, {6, 0.1}},  // shoulder, elbow, leg, foot
                              {{4, 1.0}},                              // wrist only
                              {{0, 0.25}, {6, 0.75}}});                // root, foot (an original leaf)
    const auto skeleton = composer::resultSkeleton(c, {Operation::Remove, 3});
    ASSERT_EQ(skeleton.mapping[0], (std::vector<int>{0, 1, 2, 5, 6}));  // root, spine, shoulder, leg, foot
    const std::vector<const Character*> inputs{&c};
    EXPECT_EQ(composer::weightTargets(skeleton, inputs, true), (std::vector<int>{0, 1, 1, 3, 4}));
    const auto map =
        composer::jointTransferMap(skeleton.mapping[0], c.joints, composer::weightTargets(skeleton, inputs, true));
    ASSERT_EQ(map.size(), 7u);
    EXPECT_EQ(map[3], (std::vector<Influence>{{1, 1.0}}));  // elbow -> shoulder -> spine
    EXPECT_EQ(map[4], (std::vector<Influence>{{1, 1.0}}));  // wrist -> (elbow) -> shoulder -> spine

    const auto out = transferAllPreserved(c, skeleton);
    expectNormalised(out.weights, 5);
    auto r0 = rowOf(out.weights, 0);
    EXPECT_EQ(r0.size(), 3u);
    EXPECT_NEAR(r0[1], 0.7, 1e-15);
    EXPECT_EQ(r0[3], 0.2);
    EXPECT_EQ(r0[4], 0.1);
    EXPECT_EQ(rowOf(out.weights, 1), (std::map<std::uint32_t, double>{{1, 1.0}}));
    EXPECT_EQ(rowOf(out.weights, 2), (std::map<std::uint32_t, double>{{0, 0.25}, {4, 0.75}}));
    EXPECT_EQ(out.stats.redirectedLeaves, 1u);
    EXPECT_EQ(out.stats.copiedExactly, 2u);  // rows 1 and 2 map one to one (joints renamed)
    EXPECT_EQ(out.stats.droppedJoints[0], 0u);

    // Without the leaf rule the lost joints stop at the shoulder.
    WeightTransferParams keep;
    keep.leafWeightsToParent = false;
    const auto kept = transferAllPreserved(c, skeleton, keep);
    r0 = rowOf(kept.weights, 0);
    EXPECT_NEAR(r0[2], 0.7, 1e-15);
    EXPECT_EQ(r0.count(1), 0u);
    EXPECT_EQ(kept.stats.redirectedLeaves, 0u);
}

TEST(WeightTransfer, DetachSendsTheJointsAboveToTheDetachedRoot)
{
    const Character c = body({{{1, 0.5}, {2, 0.3}, {3, 0.2}},  // spine, shoulder, elbow
                              {{5, 0.6}, {6, 0.4}}});          // leg, foot: another branch
    const auto skeleton = composer::resultSkeleton(c, {Operation::Detach, 2});
    ASSERT_EQ(skeleton.mapping[0], (std::vector<int>{2, 3, 4}));
    const auto out = transferAllPreserved(c, skeleton);
    expectNormalised(out.weights, 3);
    const auto r0 = rowOf(out.weights, 0);
    EXPECT_NEAR(r0.at(0), 0.8, 1e-15);
    EXPECT_EQ(r0.at(1), 0.2);
    EXPECT_EQ(rowOf(out.weights, 1), (std::map<std::uint32_t, double>{{0, 1.0}}));
    EXPECT_EQ(out.stats.redirectedLeaves, 0u);  // the wrist was a leaf already
}

TEST(WeightTransfer, CapKeepsTheLargestInfluences)
{
    const Character c = body({{{0, 0.3}, {1, 0.25}, {2, 0.2}, {5, 0.15}, {6, 0.1}}});
    const auto skeleton = composer::resultSkeleton(c, {Operation::Remove, 3});
    WeightTransferParams params;
    params.leafWeightsToParent = false;  // five distinct result joints
    const auto out = transferAllPreserved(c, skeleton, params);
    const auto row = out.weights.influences(0);
    ASSERT_EQ(row.size(), 4u);
    const std::array<std::uint32_t, 4> joints{0, 1, 2, 3};  // root, spine, shoulder, leg
    const std::array<double, 4> weights{0.3, 0.25, 0.2, 0.15};
    for (std::size_t k = 0; k < 4; ++k) {
        EXPECT_EQ(row[k].joint, joints[k]);
        EXPECT_NEAR(row[k].weight, weights[k] / 0.9, 1e-15);
    }
    EXPECT_EQ(out.stats.truncated, 1u);
    EXPECT_NEAR(out.stats.maxTruncatedWeight, 0.1, 1e-15);
    EXPECT_EQ(out.stats.copiedExactly, 0u);
    params.maxInfluences = 0;  // no cap: all five kept, unchanged
    const auto all = transferAllPreserved(c, skeleton, params);
    EXPECT_EQ(all.weights.influences(0).size(), 5u);
    EXPECT_EQ(all.stats.truncated, 0u);
}

TEST(WeightTransfer, VerticesWithoutOriginTakeTheNearestWeightedVertex)
{
    const auto& r = tubeReplace();
    // v0: donor vertex at z = 20 (preserved); v1: a new vertex far outside the field, joined
    // to v0 and v2 by a triangle; v2: receiver vertex 0 at z = 0, farther along the edges;
    // v3: a new vertex off the mesh, nearest in space to v2.
    const core::Index donorVertex = 20 * kSegments, receiverVertex = 0;
    core::Mesh mesh;
    mesh.addVertex(r.donor.mesh.vertices[donorVertex]);
    mesh.addVertex({60, 0, 19});
    mesh.addVertex(r.receiver.mesh.vertices[receiverVertex]);
    mesh.addVertex({-70, 0, 0});
    mesh.addTriangle(0, 1, 2);
    const std::vector<VertexSource> sources{VertexSource::preserved(1, donorVertex), VertexSource::created(),
                                            VertexSource::preserved(0, receiverVertex), VertexSource::created()};
    core::NullProgress progress;
    const auto out = composer::transferSkinWeights(r.skeleton, r.gamma, r.inputs, mesh, sources, r.field.get(), {},
                                                   progress);
    expectNormalised(out.weights, 4);
    EXPECT_EQ(out.stats.noOrigin, 2u);
    EXPECT_EQ(out.stats.filledAlongEdges, 1u);
    EXPECT_EQ(out.stats.filledBySpace, 1u);
    EXPECT_EQ(rowOf(out.weights, 1), rowOf(out.weights, 0));
    EXPECT_EQ(rowOf(out.weights, 3), rowOf(out.weights, 2));
    EXPECT_NE(rowOf(out.weights, 0), rowOf(out.weights, 2));
}

TEST(WeightTransfer, RejectsBadInputsAndCancels)
{
    const auto& r = tubeReplace();
    core::Mesh mesh;
    mesh.addVertex({2.25, 0, 10});
    const std::vector<VertexSource> created{VertexSource::created()};
    core::NullProgress progress;
    // New vertex without a field; wrong source count; a source naming a missing vertex.
    EXPECT_THROW(composer::transferSkinWeights(r.skeleton, r.gamma, r.inputs, mesh, created, nullptr, {}, progress),
                 core::InputError);
    EXPECT_THROW(composer::transferSkinWeights(r.skeleton, r.gamma, r.inputs, mesh, {}, r.field.get(), {}, progress),
                 core::InputError);
    const std::vector<VertexSource> missing{VertexSource::preserved(1, 1u << 30)};
    EXPECT_THROW(composer::transferSkinWeights(r.skeleton, r.gamma, r.inputs, mesh, missing, nullptr, {}, progress),
                 core::InputError);
    // An incomplete mapping; one input for a Replace; a threshold out of range.
    auto partial = r.gamma;
    partial[0] = r.skeleton.mapping[0];
    EXPECT_THROW(
        composer::transferSkinWeights(r.skeleton, partial, r.inputs, mesh, created, r.field.get(), {}, progress),
        core::InputError);
    const std::vector<const Character*> one{&r.receiver};
    EXPECT_THROW(composer::transferSkinWeights(r.skeleton, r.gamma, one, mesh, created, r.field.get(), {}, progress),
                 core::UsageError);
    WeightTransferParams bad;
    bad.threshold = 0.4;
    EXPECT_THROW(
        composer::transferSkinWeights(r.skeleton, r.gamma, r.inputs, mesh, created, r.field.get(), bad, progress),
        core::UsageError);
    bad = {};
    bad.maxInfluences = -1;
    EXPECT_THROW(
        composer::transferSkinWeights(r.skeleton, r.gamma, r.inputs, mesh, created, r.field.get(), bad, progress),
        core::UsageError);
    core::NullProgress cancelled;
    cancelled.requestCancel();
    EXPECT_THROW(
        composer::transferSkinWeights(r.skeleton, r.gamma, r.inputs, mesh, created, r.field.get(), {}, cancelled),
        core::Cancelled);
}
