// Fresa — check a program against the machine before a single line is sent (issue 6).
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// A job that does not fit is refused before it starts, not stopped by a soft-limit alarm
// halfway through a part. preflight() looks at the program's canonical moves (the one move
// pipeline, gcode/interpreter.hpp) and at what is known about the machine:
//
// Refusals (Severity::Refuse), each with the line that shows it:
//  - program errors (the parser's and the interpreter's);
//  - a linear axis whose extent (max - min over every move end, rapids included) exceeds
//    the profile's travel: no work offset can make it fit;
//  - A words for a controller without an A axis (its $I [AXS:] line lists the axes);
//  - A outside [minAngle, maxAngle] of a rotary axis that is not continuous;
//  - when the controller is connected, has soft limits on ($20=1, which GRBL allows only
//    with homing), and reported its work offset (WCO) and max travel ($130..$132): a move
//    whose machine position leaves [-travel, 0]. GRBL's soft limits assume this negative
//    machine space (homing at the positive end), so this is exactly the check the
//    controller would make mid-job with ALARM:2. Without soft limits the machine
//    coordinates count from wherever it was switched on, and say nothing.
// Warnings (Severity::Warn): feeds above the axis' maximum (the controller caps them, the
// estimated time is then optimistic), spindle speeds outside the profile's range.
#pragma once

#include "fresa/gcode/interpreter.hpp"
#include "fresa/machine/grbl_messages.hpp"
#include "fresa/machine/profile.hpp"

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace fresa::machine {

struct PreflightFinding {
    enum class Severity { Refuse, Warn };
    Severity severity = Severity::Refuse;
    int line = 0; ///< 1-based source line, 0 = the whole program
    std::string message;
};

/// What the connected controller told (leave empty before connecting).
struct ControllerFacts {
    std::string axisLetters;               ///< from $I [AXS:] (grblHAL), e.g. "XYZA"; "" = unknown
    std::optional<AxisVector> workOffset;  ///< WCO from a status report, mm / deg
    std::array<std::optional<double>, 3> maxTravel{}; ///< $130, $131, $132, mm
    bool softLimits = false;               ///< $20=1
};

struct PreflightReport {
    std::vector<PreflightFinding> findings; ///< refusals first, then warnings, each in line order
    gcode::Vec4 min, max;                   ///< extent of the move ends, work coordinates (mm, deg)
    bool usesA = false;
    std::size_t moves = 0;
    /// True when nothing is refused.
    bool fits() const;
    /// The refusals, one per line of text, "name:line: message".
    std::string refusalText(const std::string& name) const;
};

/// Checks `program` (interpreted with zero work offsets, so its positions are the
/// program's own work coordinates) against `profile` and `facts`.
PreflightReport preflight(const gcode::InterpretResult& program, const MachineProfile& profile,
                          const ControllerFacts& facts = {});

/// Reads the facts from `$$` replies: $20 (soft limits) and $130..$132 (max travel, mm).
/// Other lines are ignored.
void readTravelSettings(const std::vector<GrblMessage>& settings, ControllerFacts& facts);

} // namespace fresa::machine
