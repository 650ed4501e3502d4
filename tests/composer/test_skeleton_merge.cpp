// Tests of composer::resultSkeleton / replaceSkeleton (seed 4.2.1) and the joint mapping heuristic (seed 4.2.6).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/skeleton_merge.hpp"
#include "fresa/core/error.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <numbers>

using namespace fresa;
using composer::Character;
using composer::Joint;
using composer::JointOperation;
using composer::Matrix4;
using composer::Operation;

namespace {

Matrix4 pose(const Eigen::Vector3d& t, double angleDeg = 0.0, const Eigen::Vector3d& axis = Eigen::Vector3d::UnitZ())
{
    Eigen::Affine3d a = Eigen::Affine3d::Identity();
    a.translate(t);
    a.rotate(Eigen::AngleAxisd(angleDeg * std::numbers::pi / 180.0, axis.normalized()));
    return a.matrix();
}

/// root(0) -> spine(1) -> shoulder(2) -> elbow(3) -> wrist(4); root -> leg(5) -> foot(6).
/// Local rest poses with some rotations so that the global chain is not trivial.
Character body(const std::string& name = "body")
{
    Character c;
    c.name = name;
    auto add = [&](const std::string& n, int parent, const Matrix4& local) {
        Joint j;
        j.name = n;
        j.parent = parent;
        j.localRest = local;
        c.joints.push_back(j);
    };
    add("root", -1, pose({0, 0, 10}));
    add("spine", 0, pose({0, 0, 5}, 10, {1, 0, 0}));
    add("shoulder", 1, pose({2, 0, 4}, -90, {0, 1, 0}));
    add("elbow", 2, pose({3, 0, 0}, 20, {0, 0, 1}));
    add("wrist", 3, pose({3, 0, 0}));
    add("leg", 0, pose({1, 0, -5}));
    add("foot", 5, pose({0, 0, -5}));
    composer::updateGlobalRest(c.joints);
    for (auto& j : c.joints) j.inverseBind = j.globalRest.inverse();
    return c;
}

/// A donor arm: base(0) -> shoulder(1) -> elbow(2) -> spine(3, a name clash) -> tip(4),
/// somewhere else with another orientation.
Character donorArm()
{
    Character c;
    c.name = "donor";
    auto add = [&](const std::string& n, int parent, const Matrix4& local) {
        Joint j;
        j.name = n;
        j.parent = parent;
        j.localRest = local;
        c.joints.push_back(j);
    };
    add("base", -1, pose({50, -20, 3}, 45, {1, 1, 0}));
    add("shoulder", 0, pose({0, 2, 0}, 30, {0, 0, 1}));
    add("elbow", 1, pose({0, 4, 0}));
    add("spine", 2, pose({0, 4, 0}, 15, {1, 0, 0}));
    add("tip", 3, pose({0, 1, 0}));
    composer::updateGlobalRest(c.joints);
    for (auto& j : c.joints) j.inverseBind = j.globalRest.inverse();
    return c;
}

void expectMatrixNear(const Matrix4& a, const Matrix4& b, double tol)
{
    EXPECT_LE((a - b).cwiseAbs().maxCoeff(), tol) << "a =\n" << a << "\nb =\n" << b;
}

} // namespace

TEST(SkeletonMerge, RemoveKeepsTheJointsNotDescendingFromTheSelectedOne)
{
    const Character c = body();
    const auto r = composer::resultSkeleton(c, {Operation::Remove, 2});
    ASSERT_EQ(r.joints.size(), 4u);
    EXPECT_EQ(r.mapping[0], (std::vector<int>{0, 1, 5, 6}));
    EXPECT_TRUE(r.mapping[1].empty());
    EXPECT_EQ(r.mergedJoint, -1);
    const std::vector<std::string> names{"root", "spine", "leg", "foot"};
    const std::vector<int> parents{-1, 0, 0, 2};
    for (std::size_t j = 0; j < 4; ++j) {
        EXPECT_EQ(r.joints[j].name, names[j]);
        EXPECT_EQ(r.joints[j].parent, parents[j]);
        expectMatrixNear(r.joints[j].globalRest, c.joints[r.mapping[0][j]].globalRest, 0.0);
        expectMatrixNear(r.joints[j].localRest, c.joints[r.mapping[0][j]].localRest, 1e-12);
    }
}

TEST(SkeletonMerge, DetachKeepsTheSubtreeWithTheJointAsRoot)
{
    const Character c = body();
    const auto r = composer::resultSkeleton(c, {Operation::Detach, 2});
    ASSERT_EQ(r.joints.size(), 3u);
    EXPECT_EQ(r.mapping[0], (std::vector<int>{2, 3, 4}));
    EXPECT_EQ(r.joints[0].parent, -1);
    EXPECT_EQ(r.joints[1].parent, 0);
    EXPECT_EQ(r.joints[2].parent, 1);
    // The new root's local rest pose is its global one; the others are unchanged.
    expectMatrixNear(r.joints[0].localRest, c.joints[2].globalRest, 0.0);
    expectMatrixNear(r.joints[1].localRest, c.joints[3].localRest, 1e-12);
    for (std::size_t j = 0; j < 3; ++j) EXPECT_EQ(r.joints[j].inverseBind, c.joints[r.mapping[0][j]].inverseBind);
}

TEST(SkeletonMerge, RejectsRootsLeavesAndReplaceWithOneCharacter)
{
    const Character c = body();
    EXPECT_THROW(composer::resultSkeleton(c, {Operation::Remove, 0}), core::UsageError);
    EXPECT_THROW(composer::resultSkeleton(c, {Operation::Detach, 4}), core::UsageError);
    EXPECT_THROW(composer::resultSkeleton(c, {Operation::Remove, 7}), core::UsageError);
    EXPECT_THROW(composer::resultSkeleton(c, {Operation::Replace, 2}), core::UsageError);
    EXPECT_THROW(composer::replaceSkeleton(c, 2, donorArm(), 4), core::UsageError);  // donor leaf
    composer::DonorPlacement bad;
    bad.scale = 0.0;
    EXPECT_THROW(composer::donorTransform(c, 2, donorArm(), 1, bad), core::UsageError);
}

TEST(SkeletonMerge, ReplaceAlignsTheDonorJointAndMergesTheSkeletons)
{
    const Character recv = body(), donor = donorArm();
    const auto r = composer::replaceSkeleton(recv, 2, donor, 1);
    // Receiver survivors root, spine, leg, foot + merged shoulder + donor elbow, spine, tip.
    ASSERT_EQ(r.joints.size(), 8u);
    ASSERT_EQ(r.mergedJoint, 2);
    EXPECT_EQ(r.mapping[0], (std::vector<int>{0, 1, 2, 5, 6, -1, -1, -1}));
    EXPECT_EQ(r.mapping[1], (std::vector<int>{-1, -1, 1, -1, -1, 2, 3, 4}));
    const std::vector<std::string> names{"root", "spine", "shoulder", "leg", "foot", "elbow", "spine_2", "tip"};
    const std::vector<int> parents{-1, 0, 1, 0, 3, 2, 5, 6};
    for (std::size_t j = 0; j < names.size(); ++j) {
        EXPECT_EQ(r.joints[j].name, names[j]) << j;
        EXPECT_EQ(r.joints[j].parent, parents[j]) << j;
    }
    // The two joints' rest poses match after the alignment, so the average is the receiver's.
    const Matrix4 moved = r.donorTransform * donor.joints[1].globalRest;
    expectMatrixNear(moved, recv.joints[2].globalRest, 1e-9);
    expectMatrixNear(r.joints[2].globalRest, recv.joints[2].globalRest, 1e-9);
    expectMatrixNear(r.joints[2].inverseBind * r.joints[2].globalRest, Matrix4::Identity(), 1e-9);
    // Donor joints move rigidly with T; their bind stays consistent (IB * G unchanged).
    for (int d : {2, 3, 4}) {
        const int j = d + 3;
        expectMatrixNear(r.joints[j].globalRest, r.donorTransform * donor.joints[d].globalRest, 1e-9);
        expectMatrixNear(r.joints[j].inverseBind * r.joints[j].globalRest,
                         donor.joints[d].inverseBind * donor.joints[d].globalRest, 1e-9);
    }
    // Local rest poses chain back to the global ones.
    std::vector<Joint> chained = r.joints;
    composer::updateGlobalRest(chained);
    for (std::size_t j = 0; j < chained.size(); ++j) expectMatrixNear(chained[j].globalRest, r.joints[j].globalRest, 1e-9);
    // The donor's bone to its elbow keeps its length (4) after the rigid alignment.
    EXPECT_NEAR((r.joints[5].globalRest.topRightCorner<3, 1>() - recv.joints[2].globalRest.topRightCorner<3, 1>()).norm(),
                4.0, 1e-9);
}

TEST(SkeletonMerge, PlacementMovesTheDonorAndTheMergedJointIsTheAverage)
{
    const Character recv = body(), donor = donorArm();
    composer::DonorPlacement place;
    place.translation = {1, 2, 3};
    place.rotationDegrees = {0, 0, 30};
    place.scale = 2.0;
    const auto r = composer::replaceSkeleton(recv, 2, donor, 1, place);
    const Matrix4& A = recv.joints[2].globalRest;
    const Eigen::Vector3d p = A.topRightCorner<3, 1>();
    // Moved donor joint: rotated by 30 deg about Z and scaled by 2 about p, then translated.
    const Matrix4 moved = r.donorTransform * donor.joints[1].globalRest;
    const Eigen::Matrix3d Rz30 = Eigen::AngleAxisd(std::numbers::pi / 6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    EXPECT_LE((moved.topLeftCorner<3, 3>() - 2.0 * Rz30 * A.topLeftCorner<3, 3>()).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LE((moved.topRightCorner<3, 1>() - (p + place.translation)).norm(), 1e-9);
    // Average: translation halfway, rotation Rz(15) R_A, scale 1.5.
    const Matrix4& m = r.joints[2].globalRest;
    const Eigen::Matrix3d Rz15 = Eigen::AngleAxisd(std::numbers::pi / 12, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    EXPECT_LE((m.topRightCorner<3, 1>() - (p + 0.5 * place.translation)).norm(), 1e-9);
    EXPECT_LE((m.topLeftCorner<3, 3>() - 1.5 * Rz15 * A.topLeftCorner<3, 3>()).cwiseAbs().maxCoeff(), 1e-9);
    // The donor elbow hangs off the merged joint with the moved donor's global pose.
    expectMatrixNear(r.joints[5].globalRest, r.donorTransform * donor.joints[2].globalRest, 1e-9);
    expectMatrixNear(r.joints[2].globalRest * r.joints[5].localRest, r.joints[5].globalRest, 1e-9);
}

TEST(SkeletonMerge, TransformCharacterMovesMeshAndKeepsTheBind)
{
    Character c = body();
    c.mesh.addVertex({1, 2, 3});
    c.mesh.addVertex({0, 0, 0});
    c.mesh.addVertex({0, 1, 0});
    c.mesh.addTriangle(0, 1, 2);
    const Matrix4 T = pose({5, 6, 7}, 40, {1, 2, 3});
    const Character m = composer::transformCharacter(c, T);
    EXPECT_LE((m.mesh.vertices[0] - (T * Eigen::Vector4d(1, 2, 3, 1)).head<3>()).norm(), 1e-12);
    for (std::size_t j = 0; j < c.joints.size(); ++j) {
        expectMatrixNear(m.joints[j].globalRest, T * c.joints[j].globalRest, 1e-12);
        // Skinning matrices at rest stay the identity.
        expectMatrixNear(m.joints[j].globalRest * m.joints[j].inverseBind, Matrix4::Identity(), 1e-9);
    }
    std::vector<Joint> chained = m.joints;
    composer::updateGlobalRest(chained);
    for (std::size_t j = 0; j < chained.size(); ++j) expectMatrixNear(chained[j].globalRest, m.joints[j].globalRest, 1e-9);
    Matrix4 singular = Matrix4::Identity();
    singular(2, 2) = 0;
    EXPECT_THROW(composer::transformCharacter(c, singular), core::UsageError);
}

TEST(SkeletonMerge, AverageRestPoseOfEqualPosesIsThePose)
{
    const Matrix4 a = pose({1, 2, 3}, 77, {0.3, -1, 2});
    EXPECT_EQ(composer::averageRestPose(a, a), a);
    const Matrix4 b = pose({3, 2, 1}, 0);
    const Matrix4 m = composer::averageRestPose(b, pose({3, 2, 5}, 90, {1, 0, 0}));
    expectMatrixNear(m, pose({3, 2, 3}, 45, {1, 0, 0}), 1e-12);
}

TEST(SkeletonMerge, JointMatchingCompletesTheMappingByTopology)
{
    // Replace the body's shoulder with another body's shoulder (same topology): the donor's
    // elbow and wrist must map onto the receiver's elbow and wrist (gamma_1), and the
    // receiver's joints onto the donor's same-named joints (gamma_2).
    const Character recv = body(), donor = body("donor");
    const auto r = composer::replaceSkeleton(recv, 2, donor, 2);
    ASSERT_EQ(r.joints.size(), 7u);
    const auto g1 = composer::completeJointMapping(r.joints, r.mapping[0], recv.joints);
    EXPECT_EQ(g1, (std::vector<int>{0, 1, 2, 5, 6, 3, 4}));
    const auto g2 = composer::completeJointMapping(r.joints, r.mapping[1], donor.joints, r.donorTransform);
    EXPECT_EQ(g2, (std::vector<int>{0, 1, 2, 5, 6, 3, 4}));
    EXPECT_THROW(composer::completeJointMapping(r.joints, {0, 1}, recv.joints), core::UsageError);
}
