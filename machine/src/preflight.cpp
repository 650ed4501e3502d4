// SPDX-License-Identifier: GPL-3.0-or-later
// The checks before sending (preflight.hpp).
#include "fresa/machine/preflight.hpp"

#include "fresa/gcode/number_format.hpp"

#include <algorithm>
#include <cmath>
#include <variant>

namespace fresa::machine {

namespace {

std::string num(double v, int decimals = 3) { return gcode::formatNumber(v, decimals, true); }

bool moves(const gcode::Move& m)
{
    return m.kind == gcode::Move::Rapid || m.kind == gcode::Move::Feed || m.kind == gcode::Move::ArcFeed ||
           m.kind == gcode::Move::Home;
}

} // namespace

bool PreflightReport::fits() const
{
    return std::none_of(findings.begin(), findings.end(),
                        [](const PreflightFinding& f) { return f.severity == PreflightFinding::Severity::Refuse; });
}

std::string PreflightReport::refusalText(const std::string& name) const
{
    std::string out;
    for (const auto& f : findings) {
        if (f.severity != PreflightFinding::Severity::Refuse) continue;
        if (!out.empty()) out += "\n";
        out += name;
        if (f.line > 0) {
            out += ':';
            out += std::to_string(f.line);
        }
        out += ": ";
        out += f.message;
    }
    return out;
}

void readTravelSettings(const std::vector<GrblMessage>& settings, ControllerFacts& facts)
{
    for (const auto& m : settings)
        if (const auto* s = std::get_if<SettingMessage>(&m))
        {
            if (s->number && *s->number >= 130 && *s->number <= 132 && s->numeric && *s->numeric > 0)
                facts.maxTravel[static_cast<std::size_t>(*s->number - 130)] = *s->numeric;
            if (s->number && *s->number == 20 && s->numeric) facts.softLimits = *s->numeric != 0;
        }
}

PreflightReport preflight(const gcode::InterpretResult& program, const MachineProfile& profile,
                          const ControllerFacts& facts)
{
    using Sev = PreflightFinding::Severity;
    PreflightReport r;
    std::vector<PreflightFinding> refuse, warn;
    for (const auto& e : program.errors) refuse.push_back({Sev::Refuse, e.line, e.message});

    // Extents, and the line where each extreme is reached.
    std::array<int, 4> minLine{}, maxLine{};
    bool any = false;
    int firstA = 0;
    const std::array<double, 4> linearMaxFeed{profile.x.maxFeed, profile.y.maxFeed, profile.z.maxFeed, profile.a.maxFeed};
    int feedWarnLine = 0;
    double feedWarnValue = 0;
    int spindleWarnLine = 0;
    double spindleWarnValue = 0;
    gcode::Vec4 prev;
    bool havePrev = false;
    for (const gcode::Move& m : program.moves) {
        if (m.kind == gcode::Move::SpindleOn && spindleWarnLine == 0) {
            const double rpm = std::abs(m.spindle);
            if (rpm > 0 && (rpm < profile.spindle.minRpm - 1e-9 || rpm > profile.spindle.maxRpm + 1e-9)) {
                spindleWarnLine = m.line;
                spindleWarnValue = rpm;
            }
        }
        if (!moves(m)) continue;
        ++r.moves;
        for (const gcode::Vec4* p : {&m.start, &m.end}) {
            if (!any) {
                r.min = r.max = *p;
                minLine.fill(m.line);
                maxLine.fill(m.line);
                any = true;
            }
            for (int i = 0; i < 4; ++i) {
                if ((*p)[i] < r.min[i]) {
                    r.min[i] = (*p)[i];
                    minLine[static_cast<std::size_t>(i)] = m.line;
                }
                if ((*p)[i] > r.max[i]) {
                    r.max[i] = (*p)[i];
                    maxLine[static_cast<std::size_t>(i)] = m.line;
                }
            }
        }
        if (havePrev && std::abs(m.end.a - prev.a) > 1e-9 && firstA == 0) firstA = m.line;
        if (std::abs(m.end.a) > 1e-9 && firstA == 0) firstA = m.line;
        prev = m.end;
        havePrev = true;
        // Feeds: the feed of a linear move split on the axes it moves along.
        if ((m.kind == gcode::Move::Feed || m.kind == gcode::Move::ArcFeed) && feedWarnLine == 0 && m.feed > 0) {
            const double dx = m.end.x - m.start.x, dy = m.end.y - m.start.y, dz = m.end.z - m.start.z;
            const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
            const std::array<double, 3> d{dx, dy, dz};
            for (std::size_t i = 0; i < 3 && len > 0; ++i)
                if (std::abs(d[i]) / len * m.feed > linearMaxFeed[i] * (1 + 1e-9)) {
                    feedWarnLine = m.line;
                    feedWarnValue = m.feed;
                }
        }
    }
    r.usesA = firstA != 0;

    static constexpr char kAxis[] = {'X', 'Y', 'Z', 'A'};
    const std::array<const LinearAxis*, 3> axes{&profile.x, &profile.y, &profile.z};
    if (any) {
        for (std::size_t i = 0; i < 3; ++i) {
            const double extent = r.max[static_cast<int>(i)] - r.min[static_cast<int>(i)];
            if (extent > axes[i]->travel + 1e-6)
                refuse.push_back({Sev::Refuse, maxLine[i],
                                  std::string(1, kAxis[i]) + " spans " + num(extent) + " mm (" +
                                      num(r.min[static_cast<int>(i)]) + " at line " + std::to_string(minLine[i]) +
                                      " to " + num(r.max[static_cast<int>(i)]) + " here), more than the " +
                                      std::string(1, kAxis[i]) + " travel of " + profile.name + " (" +
                                      num(axes[i]->travel) + " mm)"});
        }
        if (r.usesA && !profile.a.continuous) {
            if (r.min.a < profile.a.minAngle - 1e-6)
                refuse.push_back({Sev::Refuse, minLine[3],
                                  "A goes to " + num(r.min.a) + " deg, below the A limit of " + num(profile.a.minAngle) +
                                      " deg"});
            if (r.max.a > profile.a.maxAngle + 1e-6)
                refuse.push_back({Sev::Refuse, maxLine[3],
                                  "A goes to " + num(r.max.a) + " deg, above the A limit of " + num(profile.a.maxAngle) +
                                      " deg"});
        }
        if (r.usesA && !facts.axisLetters.empty() && facts.axisLetters.find('A') == std::string::npos)
            refuse.push_back({Sev::Refuse, firstA,
                              "the program turns A, but the controller has no A axis (it reports axes " +
                                  facts.axisLetters + ")"});
        if (facts.workOffset && facts.softLimits) {
            for (std::size_t i = 0; i < 3; ++i) {
                if (!facts.maxTravel[i] || static_cast<int>(i) >= facts.workOffset->count) continue;
                const double wco = (*facts.workOffset)[static_cast<int>(i)];
                const double lo = r.min[static_cast<int>(i)] + wco, hi = r.max[static_cast<int>(i)] + wco;
                const double travel = *facts.maxTravel[i];
                if (hi > 1e-6)
                    refuse.push_back({Sev::Refuse, maxLine[i],
                                      std::string(1, kAxis[i]) + " reaches machine position " + num(hi) +
                                          " mm, beyond the home end (0) of the controller's travel; check the " +
                                          "work zero"});
                if (lo < -travel - 1e-6)
                    refuse.push_back({Sev::Refuse, minLine[i],
                                      std::string(1, kAxis[i]) + " reaches machine position " + num(lo) +
                                          " mm, beyond the controller's travel of " + num(travel) + " mm ($" +
                                          std::to_string(130 + i) + "); check the work zero"});
            }
        }
    }
    if (feedWarnLine != 0)
        warn.push_back({Sev::Warn, feedWarnLine,
                        "feed " + num(feedWarnValue, 0) + " mm/min is above an axis' maximum feed of " + profile.name +
                            "; the controller will cap it (and the time estimate is short)"});
    if (spindleWarnLine != 0)
        warn.push_back({Sev::Warn, spindleWarnLine,
                        "spindle " + num(spindleWarnValue, 0) + " rpm is outside " + profile.name + "'s range " +
                            num(profile.spindle.minRpm, 0) + "-" + num(profile.spindle.maxRpm, 0) + " rpm"});
    const auto byLine = [](const PreflightFinding& a, const PreflightFinding& b) { return a.line < b.line; };
    std::stable_sort(refuse.begin(), refuse.end(), byLine);
    std::stable_sort(warn.begin(), warn.end(), byLine);
    r.findings = std::move(refuse);
    r.findings.insert(r.findings.end(), warn.begin(), warn.end());
    return r;
}

} // namespace fresa::machine
