// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/conflict_order.hpp"

#include <cmath>
#include <limits>

namespace fresa::cam {

std::vector<std::size_t> greedyConflictOrder(const std::vector<std::vector<double>>& M)
{
    const std::size_t n = M.size();
    constexpr double inf = std::numeric_limits<double>::infinity();
    std::vector<std::size_t> order;
    order.reserve(n);
    std::vector<char> done(n, 0);
    for (std::size_t it = 0; it < n; ++it) {
        std::size_t best = n;
        double bestCost = inf, bestGain = -inf;
        for (std::size_t c = 0; c < n; ++c) {
            if (done[c]) continue;
            double cost = 0, gain = 0;
            for (std::size_t d = 0; d < n; ++d)
                if (!done[d]) {
                    cost += M[c][d];
                    gain += M[d][c];
                }
            // eq. A.9; ties: the largest area that stops conflicting (sum of M(d, c)).
            if (cost < bestCost - 1e-9 || (std::abs(cost - bestCost) <= 1e-9 && gain > bestGain + 1e-9)) {
                best = c;
                bestCost = cost;
                bestGain = gain;
            }
        }
        done[best] = 1;
        order.push_back(best);
    }
    return order;
}

} // namespace fresa::cam
