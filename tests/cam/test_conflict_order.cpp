// SPDX-License-Identifier: GPL-3.0-or-later
// The greedy milling order of eq. A.9 on conflict matrices with known answers.
#include "fresa/cam/conflict_order.hpp"

#include <gtest/gtest.h>

namespace fresa::cam {
namespace {

TEST(ConflictOrder, TheSetupThatReachesLeastOfTheOthersGoesFirst)
{
    // 0 reaches 5 mm^2 of 1 and 3 of 2; 1 reaches nothing; 2 reaches 1 mm^2 of 0.
    const std::vector<std::vector<double>> M{{0, 5, 3}, {0, 0, 0}, {1, 0, 0}};
    // First 1 (cost 0). Then between 0 (cost 3 against 2) and 2 (cost 1 against 0): 2. Then 0.
    EXPECT_EQ(greedyConflictOrder(M), (std::vector<std::size_t>{1, 2, 0}));
}

TEST(ConflictOrder, TiesGoToTheLargestAreaThatStopsConflictingThenTheLowerIndex)
{
    // Nobody reaches anything but 2 would be reached by 0 (4 mm^2): costs 4, 0, 0; the tie
    // between 1 and 2 goes to 2, whose milling stops 4 mm^2 of conflicts (M[0][2]); then 0
    // and 1 tie at cost 0 and gain 0: the lower index.
    const std::vector<std::vector<double>> M{{0, 0, 4}, {0, 0, 0}, {0, 0, 0}};
    EXPECT_EQ(greedyConflictOrder(M), (std::vector<std::size_t>{2, 0, 1}));
    // All zero: index order.
    const std::vector<std::vector<double>> Z(4, std::vector<double>(4, 0.0));
    EXPECT_EQ(greedyConflictOrder(Z), (std::vector<std::size_t>{0, 1, 2, 3}));
    EXPECT_TRUE(greedyConflictOrder({}).empty());
}

} // namespace
} // namespace fresa::cam
