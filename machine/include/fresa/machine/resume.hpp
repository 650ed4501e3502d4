// Fresa — resume a program from a given line, with the modal state rebuilt (issue 6).
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// After a stop, an alarm or a pulled cable the operator restarts the job from a line N
// (usually the line after the last acknowledged one, JobLogSummary). Sending lines N.. on
// their own is wrong: the controller has forgotten the units, the distance and feed modes,
// the feed, the spindle and where the tool should be. planResume() runs the program's lines
// before N through the interpreter (gcode/interpreter.hpp, the one move pipeline) and
// writes a short preamble that puts the machine where line N expects it:
//
//   G21 G90 G94 G17 G54          units mm, absolute, feed per minute, plane, work offset
//   G0 Z<safe>                   retract first (the tool may sit in the cut)
//   S<rpm> M3 / M4, G4 P<s>      the spindle as it was, given time to reach its speed
//   G0 A<a>                      turn the part at the safe height
//   G0 X<x> Y<y>                 above the resume point
//   G1 Z<z> F<plunge>            down to where line N starts, at the plunge feed
//   then G20 / G91 / G93 / G18 / F<feed> / M7 M8 as line N expects, and the lines N...
//
// Every position is in work coordinates (the program's own numbers, mm and degrees): the
// controller keeps its G54..G59 offsets across a reset. The safe height defaults to the
// highest Z any rapid of the whole program reaches, the clearance the program itself uses
// before turning A (Fresa's posts rotate only there).
//
// Refused, with the line that makes it impossible (core::InputError(name, line, ...)):
// - a parse or interpreter error before N (the state at N is not known);
// - the program ended (M2/M30) before N;
// - G92 before N (a temporary offset the controller lost with the reset), or a G28/G30/G53
//   move after which some axis is not set again by an absolute move before N (the
//   position depends on the machine, not on the program);
// - a line N past the last line that holds a command.
// N pointing at a blank or comment line resumes at the next line with a command.
#pragma once

#include "fresa/gcode/interpreter.hpp"
#include "fresa/machine/grbl_streamer.hpp"

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace fresa::machine {

struct ResumeParams {
    /// Height the tool retracts to before anything else moves, mm in work coordinates.
    /// 0 = auto: the highest Z reached by a rapid in the whole program (its clearance
    /// height). Exactly 0 is never a sensible retract height: it is the rotary axis in a
    /// side setup and the part's top in an end setup.
    double safeZ = 0.0;
    /// Feed of the plunge from the safe height to the resume point, mm/min (> 0). The
    /// program's own feed at N is used when it is lower.
    double plungeFeed = 300.0;
    /// Dwell after the spindle starts, s (>= 0); GRBL's G4 P is in seconds.
    double spinUpSeconds = 3.0;
};

/// Flags: resume-safe-z (0 = auto), resume-plunge-feed, resume-spin-up.
const core::ParamTable<ResumeParams>& resumeParamTable();

struct ResumePlan {
    /// The preamble, then the program's lines from the resume line on. The preamble lines
    /// carry sourceLine = resumeLine - 1: acknowledging them completes nothing new, so a
    /// job log of the resumed run still names the right line to resume after.
    std::vector<StreamLine> lines;
    std::size_t preambleLines = 0;
    std::int64_t resumeLine = 0;  ///< the first program line sent (>= the requested line)
    gcode::MachineState state;    ///< the interpreter's state before the resume line
    gcode::Vec4 workPosition;     ///< where the tool must be then, work coordinates (mm, deg)
    double safeZ = 0.0;           ///< the retract height used, mm
    /// For the operator: the tool that must be in the spindle, spindle speed, and what the
    /// preamble does, one sentence each.
    std::vector<std::string> notes;
};

/// Builds the resumed job for `text` (the whole program as read from disk, `name` for
/// messages) starting at 1-based source line `fromLine`. Throws core::UsageError when
/// fromLine < 1 or params are out of range, core::InputError as listed above.
ResumePlan planResume(std::string_view text, const std::string& name, std::int64_t fromLine,
                      const ResumeParams& params = {});

} // namespace fresa::machine
