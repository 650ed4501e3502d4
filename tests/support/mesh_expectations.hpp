// GoogleTest expectations on meshes, shared by the test suites.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "fresa/core/check.hpp"
#include "fresa/core/mesh.hpp"

#include <gtest/gtest.h>

#include <string>

namespace fresa::test {

/// Expects `m` closed, manifold and consistently oriented with a positive volume
/// (outward faces); `what` names it in the messages.
inline void expectClosedOutward(const core::Mesh& m, const std::string& what)
{
    core::CheckParams cp;
    cp.selfIntersections = false;
    const auto r = core::checkMesh(m, cp);
    EXPECT_TRUE(r.closed()) << what << ": " << r.boundaryEdgeCount << " boundary edges";
    EXPECT_TRUE(r.manifold()) << what;
    EXPECT_TRUE(r.oriented()) << what;
    ASSERT_TRUE(r.volume.has_value()) << what;
    EXPECT_GT(*r.volume, 0.0) << what << ": not outward";
}

} // namespace fresa::test
