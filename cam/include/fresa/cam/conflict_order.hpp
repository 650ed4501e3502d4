// Fresa — the greedy milling order of the side setups (seed A.3.5, eqs. A.7–A.9), shared by the job and the fabrication sequence.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include <cstddef>
#include <vector>

namespace fresa::cam {

/// Greedy order of eq. A.9 over the conflict matrix of eq. A.7: M[c][d] (mm^2, >= 0) is the
/// area of setup d's chart faces that milling setup c reaches (n x n, the diagonal unused).
/// Repeatedly takes the setup whose conflicts with the setups not yet milled sum least; a
/// tie (within 1e-9 mm^2) goes to the largest area that stops conflicting (the sum of
/// M[d][c] over the setups left, as the seed breaks ties), then to the lower index.
/// Returns the n setup indices in milling order. Deterministic; O(n^3).
std::vector<std::size_t> greedyConflictOrder(const std::vector<std::vector<double>>& M);

} // namespace fresa::cam
