// The loader's rest pose for joints without a bind matrix (the Root of Testwuson.X).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/character.hpp"
#include "fresa/composer/character_io.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

using namespace fresa;
using namespace fresa::composer;

namespace {

Matrix4 translation(double x, double y, double z)
{
    Matrix4 m = Matrix4::Identity();
    m.block<3, 1>(0, 3) = Eigen::Vector3d(x, y, z);
    return m;
}

/// Root (no bind matrix) -> Child (bound) -> Tip (no bind matrix, no vertices), as a file
/// gives them: rest poses that differ from the child's bind pose.
Character fileCharacter()
{
    Character c;
    c.mesh.addVertex(core::Vec3(0, 0, -1));
    c.mesh.addVertex(core::Vec3(1, 0, -1));
    c.mesh.addVertex(core::Vec3(0, 1, -1));
    c.mesh.addTriangle(0, 1, 2);
    c.weights.start = {0, 1, 2, 3};
    c.weights.entries = {{1, 1.0}, {1, 1.0}, {1, 1.0}};
    Joint root{"Root", -1, translation(0, 0.5, 0), translation(0, 0.5, 0), translation(0, -0.5, 0)};
    Joint child{"Child", 0, translation(0, 0, -1), translation(0, 0.5, -1), translation(0, 0, 1.07)};  // bind at z = -1.07
    Joint tip{"Tip", 1, translation(0.3, 0, 0), translation(0.3, 0.5, -1), Matrix4::Identity()};
    c.joints = {root, child, tip};
    return c;
}

} // namespace

TEST(CharacterRest, AJointWithoutBindMatrixSitsWhereItsBoundChildPutsIt)
{
    Character c = fileCharacter();
    LoadReport report;
    detail::finishLoadedCharacter(c, "rig.glb", LoadOptions{}, report, {0, 1, 0});
    // The child sits in its bind pose; the root at the child's bind pose through the file's
    // local transform (the bone keeps its 1-unit length), not at its own file rest pose.
    EXPECT_TRUE(c.joints[1].globalRest.isApprox(translation(0, 0, -1.07), 1e-12));
    EXPECT_TRUE(c.joints[0].globalRest.isApprox(translation(0, 0, -0.07), 1e-12)) << c.joints[0].globalRest;
    EXPECT_TRUE(c.joints[1].localRest.isApprox(translation(0, 0, -1), 1e-12));
    // A joint below follows its parent with its own file local transform.
    EXPECT_TRUE(c.joints[2].globalRest.isApprox(translation(0.3, 0, -1.07), 1e-12));
    // Every joint without a bind matrix gets the inverse of its rest pose as one.
    EXPECT_TRUE((c.joints[0].inverseBind * c.joints[0].globalRest).isApprox(Matrix4::Identity(), 1e-12));
    EXPECT_FALSE(report.warnings.empty());  // the rest pose differed from the bind pose
}
