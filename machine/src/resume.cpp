// SPDX-License-Identifier: GPL-3.0-or-later
// Resume from a line: interpret the lines before it, rebuild the modal state (resume.hpp).
#include "fresa/machine/resume.hpp"

#include "fresa/gcode/number_format.hpp"
#include "fresa/gcode/parser.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

namespace fresa::machine {

namespace {

bool isG(const gcode::Word& w, double code) { return w.letter == 'G' && std::abs(w.value - code) < 1e-6; }
bool isM(const gcode::Word& w, double code) { return w.letter == 'M' && std::abs(w.value - code) < 1e-6; }

int axisIndex(char letter)
{
    switch (letter) {
    case 'X': return 0;
    case 'Y': return 1;
    case 'Z': return 2;
    case 'A': return 3;
    default: return -1;
    }
}

std::string mm(double v) { return gcode::formatNumber(v, 3, true); }

/// What a scan of the blocks before the resume line finds that the interpreter's state
/// does not hold: axes whose work position depends on the machine, coolant, G92.
struct PrefixScan {
    std::array<std::optional<int>, 4> unknownSince{}; ///< line of the G28/G30/G53 move
    std::optional<int> g92Line;
    bool flood = false;
    bool mist = false;
};

PrefixScan scanPrefix(const std::vector<gcode::Block>& blocks, std::int64_t before)
{
    PrefixScan scan;
    bool absolute = true;
    for (const gcode::Block& b : blocks) {
        if (b.line >= before) break;
        bool machineMove = false; // G28, G30 or G53: the named axes (all for bare G28/G30) end at machine positions
        bool storesOnly = false;  // G28.1, G30.1, G10: axis words are data, not a move
        bool homeAll = false;
        for (const gcode::Word& w : b.words) {
            if (isG(w, 90)) absolute = true;
            if (isG(w, 91)) absolute = false;
            if (isG(w, 92) || isG(w, 92.2) || isG(w, 92.3)) scan.g92Line = scan.g92Line.value_or(b.line);
            if (isG(w, 28) || isG(w, 30)) machineMove = homeAll = true;
            if (isG(w, 53)) machineMove = true;
            if (isG(w, 28.1) || isG(w, 30.1) || isG(w, 10) || isG(w, 92.1)) storesOnly = true;
            if (isM(w, 7)) scan.mist = true;
            if (isM(w, 8)) scan.flood = true;
            if (isM(w, 9)) scan.flood = scan.mist = false;
            if (isM(w, 2) || isM(w, 30)) scan.flood = scan.mist = false;
        }
        bool anyAxis = false;
        for (const gcode::Word& w : b.words) {
            const int a = axisIndex(w.letter);
            if (a < 0) continue;
            anyAxis = true;
            if (storesOnly) continue;
            if (machineMove)
                scan.unknownSince[static_cast<std::size_t>(a)] = b.line;
            else if (absolute)
                scan.unknownSince[static_cast<std::size_t>(a)].reset();
        }
        if (machineMove && homeAll && !anyAxis)
            for (auto& u : scan.unknownSince) u = b.line;
    }
    return scan;
}

} // namespace

const core::ParamTable<ResumeParams>& resumeParamTable()
{
    static const core::ParamTable<ResumeParams> t{
        {"resume-safe-z", &ResumeParams::safeZ, "mm", -10000, 10000,
         "height to retract to before moving to the resume point, work coordinates (0 = the program's highest rapid)"},
        {"resume-plunge-feed", &ResumeParams::plungeFeed, "mm/min", 1, 100000,
         "feed of the plunge from the safe height down to the resume point (the program's feed when lower)"},
        {"resume-spin-up", &ResumeParams::spinUpSeconds, "s", 0, 600,
         "dwell after restarting the spindle, before the first move"},
    };
    return t;
}

ResumePlan planResume(std::string_view text, const std::string& name, std::int64_t fromLine, const ResumeParams& params)
{
    if (fromLine < 1) throw core::UsageError("resume line must be 1 or more, got " + std::to_string(fromLine));
    resumeParamTable().validate(params, "resume");

    const std::vector<StreamLine> all = prepareProgram(text, name);
    const auto first = std::find_if(all.begin(), all.end(), [&](const StreamLine& l) { return l.sourceLine >= fromLine; });
    if (first == all.end())
        throw core::InputError(name, fromLine,
                               "nothing to resume: the program's last command is on line " +
                                   std::to_string(all.empty() ? 0 : all.back().sourceLine));
    ResumePlan plan;
    plan.resumeLine = first->sourceLine;

    const gcode::ParseResult parsed = gcode::parse(text, name);
    for (const auto& e : parsed.errors)
        if (e.line < plan.resumeLine)
            throw core::InputError(name, e.line,
                                   "cannot rebuild the state at line " + std::to_string(plan.resumeLine) + ": " +
                                       e.message);
    gcode::ParseResult prefix;
    prefix.name = name;
    for (const auto& b : parsed.blocks)
        if (b.line < plan.resumeLine) prefix.blocks.push_back(b);

    gcode::InterpretParams ip;
    const gcode::InterpretResult before = gcode::interpret(prefix, ip);
    if (!before.errors.empty())
        throw core::InputError(name, before.errors.front().line,
                               "cannot rebuild the state at line " + std::to_string(plan.resumeLine) + ": " +
                                   before.errors.front().message);
    if (before.finalState.ended) {
        int endLine = 0;
        for (const auto& m : before.moves)
            if (m.kind == gcode::Move::End) endLine = m.line;
        throw core::InputError(name, endLine,
                               "the program ends here (M2/M30), before the resume line " +
                                   std::to_string(plan.resumeLine));
    }
    const PrefixScan scan = scanPrefix(parsed.blocks, plan.resumeLine);
    if (scan.g92Line)
        throw core::InputError(name, *scan.g92Line,
                               "G92 sets a temporary offset the controller forgets on reset; cannot resume after it");
    static constexpr char kAxes[] = {'X', 'Y', 'Z', 'A'};
    for (std::size_t a = 0; a < 4; ++a)
        if (scan.unknownSince[a])
            throw core::InputError(name, *scan.unknownSince[a],
                                   std::string("this move leaves ") + kAxes[a] +
                                       " at a machine position, and no absolute move sets it again before line " +
                                       std::to_string(plan.resumeLine) + "; resume from a later line");

    const gcode::MachineState& st = before.finalState;
    plan.state = st;
    const gcode::Vec4 offset = st.workOffsets[static_cast<std::size_t>(st.wcs)];
    for (int i = 0; i < 4; ++i) plan.workPosition[i] = st.position[i] - offset[i];

    // The clearance height: the highest rapid of the whole program (the full interpretation
    // stops at nothing: errors after the resume line are the controller's to report).
    bool usesA = false;
    for (const auto& b : parsed.blocks)
        for (const auto& w : b.words) usesA = usesA || w.letter == 'A';
    double safe = params.safeZ;
    if (safe == 0.0) {
        const gcode::InterpretResult whole = gcode::interpret(parsed, ip);
        std::optional<double> highest;
        for (const auto& m : whole.moves)
            if (m.kind == gcode::Move::Rapid) highest = std::max(highest.value_or(m.end.z), m.end.z);
        if (!highest)
            throw core::InputError(name, "the program has no rapid move to take a safe height from; give the "
                                         "retract height (--resume-safe-z)");
        safe = *highest - offset.z;
    }
    safe = std::max(safe, plan.workPosition.z);
    plan.safeZ = safe;

    // The preamble. Numbers in mm (G21) whatever the program uses; its own units come back
    // at the end, before its lines.
    std::vector<std::string> pre;
    pre.push_back("G21 G90 G94 G17 G" + std::to_string(54 + st.wcs));
    if (st.arcDistanceMode == gcode::DistanceMode::Absolute) pre.push_back("G90.1");
    pre.push_back("G0 Z" + mm(safe));
    const gcode::Vec4& p = plan.workPosition;
    if (st.spindle != gcode::SpindleDirection::Off) {
        std::string on = "S";
        on += gcode::formatNumber(st.spindleSpeed, 0, true);
        on += st.spindle == gcode::SpindleDirection::Clockwise ? " M3" : " M4";
        pre.push_back(std::move(on));
        if (params.spinUpSeconds > 0) pre.push_back("G4 P" + gcode::formatNumber(params.spinUpSeconds, 3, true));
    } else {
        pre.push_back("M5");
    }
    if (usesA) pre.push_back("G0 A" + mm(p.a));
    pre.push_back("G0 X" + mm(p.x) + " Y" + mm(p.y));
    if (p.z < safe - 1e-9) {
        double plunge = params.plungeFeed;
        if (st.feedMode == gcode::FeedMode::UnitsPerMinute && st.feed > 0) plunge = std::min(plunge, st.feed);
        pre.push_back("G1 Z" + mm(p.z) + " F" + gcode::formatNumber(plunge, 1, true));
    }
    if (st.plane == gcode::Plane::XZ) pre.push_back("G18");
    if (st.plane == gcode::Plane::YZ) pre.push_back("G19");
    if (st.units == gcode::Units::Inches) pre.push_back("G20");
    if (st.distanceMode == gcode::DistanceMode::Incremental) pre.push_back("G91");
    if (st.feedMode == gcode::FeedMode::InverseTime)
        pre.push_back("G93");
    else if (st.feed > 0)
        pre.push_back("F" + gcode::formatNumber(st.units == gcode::Units::Inches ? st.feed / 25.4 : st.feed, 4, true));
    if (scan.mist) pre.push_back("M7");
    if (scan.flood) pre.push_back("M8");

    for (const std::string& line : pre) plan.lines.push_back({cleanGcodeLine(line), plan.resumeLine - 1});
    plan.preambleLines = plan.lines.size();
    plan.lines.insert(plan.lines.end(), first, all.end());

    const int tool = st.tool != 0 ? st.tool : st.selectedTool;
    if (tool != 0) plan.notes.push_back("tool T" + std::to_string(tool) + " must be in the spindle");
    plan.notes.push_back(st.spindle == gcode::SpindleDirection::Off
                             ? std::string("spindle stays off")
                             : "spindle " + gcode::formatNumber(st.spindleSpeed, 0, true) + " rpm " +
                                   (st.spindle == gcode::SpindleDirection::Clockwise ? "M3" : "M4") + ", " +
                                   gcode::formatNumber(params.spinUpSeconds, 1, true) + " s to spin up");
    plan.notes.push_back("retract to Z " + mm(safe) + " mm, " + (usesA ? "turn A to " + mm(p.a) + " deg, " : "") +
                         "go to X " + mm(p.x) + " Y " + mm(p.y) + " mm, down to Z " + mm(p.z) + " mm");
    plan.notes.push_back("then line " + std::to_string(plan.resumeLine) + " onwards (" +
                         std::to_string(plan.lines.size() - plan.preambleLines) + " lines)");
    return plan;
}

} // namespace fresa::machine
