// Fresa — toolpath helpers.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/toolpath.hpp"

namespace fresa::cam {

const char* moveKindName(MoveKind kind)
{
    switch (kind) {
    case MoveKind::Rapid: return "rapid";
    case MoveKind::Cut: return "cut";
    case MoveKind::Ramp: return "ramp";
    case MoveKind::Link: return "link";
    }
    return "?";
}

double Toolpath::length(MoveKind kind) const
{
    double total = 0.0;
    for (std::size_t i = 1; i < moves.size(); ++i)
        if (moves[i].kind == kind) total += (moves[i].to - moves[i - 1].to).norm();
    return total;
}

} // namespace fresa::cam
