// SPDX-License-Identifier: GPL-3.0-or-later
// The common post engine: header, modal state, moves, end sequence (post.hpp).
#include "fresa/gcode/post.hpp"

#include "fresa/core/error.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <ctime>
#include <optional>
#include <string>
#include <vector>

namespace fresa::gcode {

namespace {

// Printable ASCII only, no parentheses (LinuxCNC refuses nested comments), no control
// characters: the same bytes are safe on every controller.
std::string sanitiseComment(std::string_view text)
{
    std::string out;
    out.reserve(text.size());
    for (const char ch : text) {
        const auto c = static_cast<unsigned char>(ch);
        if (c == '(')
            out += '[';
        else if (c == ')')
            out += ']';
        else if (c == '\t' || c == '\n' || c == '\r')
            out += ' ';
        else if (c < 32 || c > 126)
            out += '?';
        else
            out += ch;
    }
    // LinuxCNC gives "(MSG," "(DEBUG," "(PRINT," "(LOG..." "(PROBE..." "(ABORT," a meaning;
    // an ordinary comment must not start like one.
    std::size_t first = out.find_first_not_of(' ');
    if (first != std::string::npos) {
        std::string head;
        for (std::size_t k = first; k < out.size() && std::isalpha(static_cast<unsigned char>(out[k])); ++k)
            head += static_cast<char>(std::toupper(static_cast<unsigned char>(out[k])));
        for (const char* special :
             {"MSG", "DEBUG", "PRINT", "LOG", "LOGOPEN", "LOGAPPEND", "LOGCLOSE", "PROBEOPEN", "PROBECLOSE", "ABORT"})
            if (head == special) {
                out.insert(first, "- ");
                break;
            }
    }
    return out;
}

// Splits `text` into pieces of at most `width` characters, at blanks where possible.
std::vector<std::string> wrap(std::string_view text, std::size_t width)
{
    std::vector<std::string> lines;
    std::string current;
    std::size_t k = 0;
    while (k < text.size()) {
        while (k < text.size() && text[k] == ' ') ++k;
        std::size_t e = k;
        while (e < text.size() && text[e] != ' ') ++e;
        std::string_view w = text.substr(k, e - k);
        k = e;
        if (w.empty()) break;
        while (!w.empty()) {
            const std::size_t need = current.empty() ? w.size() : current.size() + 1 + w.size();
            if (need <= width) {
                if (!current.empty()) current += ' ';
                current += w;
                w = {};
            } else if (current.empty()) { // a word longer than a line: cut it
                current = std::string(w.substr(0, width));
                w = w.substr(width);
                lines.push_back(std::move(current));
                current.clear();
            } else {
                lines.push_back(std::move(current));
                current.clear();
            }
        }
    }
    if (!current.empty() || lines.empty()) lines.push_back(std::move(current));
    return lines;
}

std::string formatDuration(double seconds)
{
    const long long total = std::llround(std::max(0.0, seconds));
    const long long h = total / 3600, m = (total / 60) % 60, s = total % 60;
    const auto two = [](long long v) { return (v < 10 ? "0" : "") + std::to_string(v); };
    return std::to_string(h) + " h " + two(m) + " min " + two(s) + " s = " + std::to_string(total) + " s";
}

std::string utcNow()
{
    const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", &tm);
    return buf;
}

std::string orDash(const std::string& s)
{
    return s.empty() ? std::string("-") : s;
}

} // namespace

// ---------------------------------------------------------------------------------------------
// Names

std::string_view dialectName(Dialect dialect)
{
    switch (dialect) {
    case Dialect::Uccnc:
        return "uccnc";
    case Dialect::GrblHal:
        return "grblhal";
    case Dialect::Grbl:
        return "grbl";
    case Dialect::LinuxCnc:
        return "linuxcnc";
    }
    return "?";
}

Dialect parseDialect(std::string_view name)
{
    for (Dialect d : {Dialect::Uccnc, Dialect::GrblHal, Dialect::Grbl, Dialect::LinuxCnc})
        if (dialectName(d) == name) return d;
    throw core::UsageError("unknown post '" + std::string(name) + "': expected uccnc, grblhal, grbl or linuxcnc");
}

std::string_view fileExtension(Dialect dialect)
{
    switch (dialect) {
    case Dialect::Uccnc:
        return ".tap";
    case Dialect::GrblHal:
        return ".nc";
    case Dialect::Grbl:
        return ".nc";
    case Dialect::LinuxCnc:
        return ".ngc";
    }
    return ".nc";
}

const DialectWriter& dialectWriter(Dialect dialect)
{
    switch (dialect) {
    case Dialect::Uccnc:
        return uccncWriter();
    case Dialect::GrblHal:
        return grblHalWriter();
    case Dialect::Grbl:
        return grblWriter();
    case Dialect::LinuxCnc:
        return linuxCncWriter();
    }
    throw core::UsageError("unknown post dialect");
}

void DialectWriter::checkAxes(const AxisTargets&, std::size_t) const {}

void DialectWriter::pause(PostOutput& out, const Pause& pause) const
{
    pausePrompt(out, pause);
}

void DialectWriter::nativeToolChange(PostOutput& out, const ToolChange& change)
{
    out.comment("Tool change: " + describeTool(change.tool, change.name, change.diameter, out.options().format));
    out.code("T" + std::to_string(change.tool) + " M6");
}

void DialectWriter::operatorToolChange(PostOutput& out, const ToolChange& change)
{
    out.message("change to tool " + describeTool(change.tool, change.name, change.diameter, out.options().format) +
                ", set its length, then resume");
    // The T word names the tool for readers of the program (a simulator, a sender); GRBL
    // and grblHAL take it and do nothing with it without M6.
    std::string code = "T";
    code += std::to_string(change.tool);
    code += " M0";
    out.code(code);
}

void DialectWriter::pausePrompt(PostOutput& out, const Pause& pause)
{
    out.message(pause.message);
    out.code("M0");
}

std::string describeTool(int tool, const std::string& name, double diameter, const NumberFormat& format)
{
    std::string out = "T";
    out += std::to_string(tool);
    out += ' ';
    out += orDash(name);
    out += ", D";
    out += formatNumber(diameter, format.linearDecimals, true);
    out += " mm";
    return out;
}

// ---------------------------------------------------------------------------------------------
// PostOutput

PostOutput::PostOutput(std::string_view dialectTitle, int maxLineLength, const PostOptions& options)
    : title_(dialectTitle), maxLineLength_(maxLineLength), options_(options), nextLineNumber_(options.lineNumberStep)
{
    if (options.lineNumbers && options.lineNumberStep <= 0)
        throw core::UsageError("post options: the line number step must be > 0, got " +
                               std::to_string(options.lineNumberStep));
}

void PostOutput::setInstruction(std::size_t index, const char* kind)
{
    instruction_ = index;
    kind_ = kind;
}

std::string PostOutput::nextPrefix()
{
    // The header stays unnumbered: it is read by people, and numbering starts at the code.
    if (!options_.lineNumbers || (instruction_ == 0 && std::string_view(kind_) == "header")) return {};
    std::string p = "N" + std::to_string(nextLineNumber_) + " ";
    nextLineNumber_ += options_.lineNumberStep;
    return p;
}

void PostOutput::emit(const std::string& prefix, std::string_view body)
{
    const std::size_t length = prefix.size() + body.size();
    if (length > static_cast<std::size_t>(maxLineLength_)) {
        const std::string where = instruction_ == 0
                                      ? std::string("the ") + kind_
                                      : "instruction " + std::to_string(instruction_) + " (" + kind_ + ")";
        throw core::Error(title_ + " post: " + where + " gives a line of " + std::to_string(length) +
                          " characters, more than the " + std::to_string(maxLineLength_) +
                          " the controller accepts: " + prefix + std::string(body));
    }
    text_ += prefix;
    text_ += body;
    text_ += '\n';
}

void PostOutput::code(std::string_view line)
{
    emit(nextPrefix(), line);
}

void PostOutput::commentLines(std::string_view prefix, std::string_view text)
{
    const std::string clean = sanitiseComment(text);
    // Room for the body: the limit less "N<number> ", "(", prefix and ")". The line number
    // width grows; reserve the widest a program of this size could need (12 characters).
    const std::size_t numberRoom = options_.lineNumbers ? 12 : 0;
    const std::size_t fixed = numberRoom + 2 + prefix.size();
    const std::size_t width =
        static_cast<std::size_t>(maxLineLength_) > fixed + 8 ? static_cast<std::size_t>(maxLineLength_) - fixed : 8;
    for (const std::string& piece : wrap(clean, width)) emit(nextPrefix(), "(" + std::string(prefix) + piece + ")");
}

void PostOutput::comment(std::string_view text)
{
    commentLines("", text);
}

void PostOutput::message(std::string_view text)
{
    commentLines("MSG, ", text);
}

void PostOutput::codeWithComment(std::string_view line, std::string_view text)
{
    const std::string clean = sanitiseComment(text);
    const std::size_t numberRoom = options_.lineNumbers ? 12 : 0;
    if (numberRoom + line.size() + 3 + clean.size() <= static_cast<std::size_t>(maxLineLength_)) {
        code(std::string(line) + " (" + clean + ")");
        return;
    }
    comment(text);
    code(line);
}

// ---------------------------------------------------------------------------------------------
// The engine

namespace {

class Engine {
public:
    Engine(const DialectWriter& writer, const PostOptions& options)
        : writer_(writer), options_(options), out_(writer.title(), writer.maxLineLength(), options)
    {
    }

    std::string run(const Program& program)
    {
        header(program.header);
        out_.setInstruction(0, "preamble");
        out_.code("G21");
        out_.code(writer_.traits().modes);
        const auto& list = program.instructions;
        if (list.empty() || !std::holds_alternative<End>(list.back()))
            throw core::Error(std::string(writer_.title()) +
                              " post: the program does not end with an End instruction (ProgramBuilder::end)");
        for (std::size_t k = 0; k < list.size(); ++k) {
            index_ = k + 1;
            out_.setInstruction(index_, instructionName(list[k]));
            if (std::holds_alternative<End>(list[k]) && k + 1 != list.size())
                throw core::Error(std::string(writer_.title()) + " post: instruction " + std::to_string(index_) +
                                  " is an End before the last instruction");
            std::visit([this](const auto& i) { write(i); }, list[k]);
        }
        return out_.take();
    }

private:
    const NumberFormat& fmt() const { return options_.format; }

    [[noreturn]] void fail(const std::string& what) const
    {
        throw core::Error(std::string(writer_.title()) + " post: instruction " + std::to_string(index_) + ": " + what);
    }

    void header(const ProgramHeader& h)
    {
        out_.setInstruction(0, "header");
        if (!options_.programName.empty()) out_.comment("Program: " + options_.programName);
        out_.comment("Fresa G-code for " + std::string(writer_.title()) + ", mm and degrees");
        out_.comment("Setup: " + orDash(h.setup));
        if (h.tools.empty()) out_.comment("Tool: -");
        for (const HeaderTool& t : h.tools) out_.comment("Tool: " + describeTool(t.tool, t.name, t.diameter, fmt()));
        out_.comment("Stock: " + orDash(h.stock));
        out_.comment("Zero: " + orDash(h.zero));
        out_.comment("Estimated time: " + formatDuration(h.estimatedSeconds));
        for (const std::string& note : h.notes) out_.comment(note);
        if (options_.timestamp) out_.comment("Posted: " + utcNow());
    }

    void axisWords(std::string& line, const AxisTargets& t) const
    {
        if (t.x) appendAxis(line, 'X', *t.x);
        if (t.y) appendAxis(line, 'Y', *t.y);
        if (t.z) appendAxis(line, 'Z', *t.z);
        if (t.a) appendAxis(line, 'A', *t.a);
    }

    void appendAxis(std::string& line, char letter, double v) const
    {
        line += ' ';
        appendWord(line, letter, v, fmt());
    }

    void track(const AxisTargets& t)
    {
        if (t.x) pos_.x = t.x;
        if (t.y) pos_.y = t.y;
        if (t.z) pos_.z = t.z;
        if (t.a) pos_.a = t.a;
    }

    void checkTarget(const AxisTargets& t)
    {
        if (t.empty()) fail("a move with no axis");
        writer_.checkAxes(t, index_);
    }

    // "G94 " when leaving G93 (the feed must then be written again).
    std::string unitsPerMinute()
    {
        if (!inverseTime_) return {};
        inverseTime_ = false;
        feed_.reset();
        return "G94 ";
    }

    void feedWord(std::string& line, double feed)
    {
        const std::string w = word('F', feed, fmt());
        if (feed_ && *feed_ == w) return;
        line += ' ';
        line += w;
        feed_ = w;
    }

    void write(const Comment& c) { out_.comment(c.text); }

    void write(const ToolChange& c)
    {
        out_.code("M5");
        writer_.toolChange(out_, c);
    }

    void write(const Spindle& s)
    {
        if (s.direction == SpindleDirection::Off) {
            out_.code("M5");
            return;
        }
        std::string line = word('S', s.rpm, fmt());
        line += s.direction == SpindleDirection::Clockwise ? " M3" : " M4";
        out_.code(line);
    }

    void write(const Rapid& r)
    {
        checkTarget(r.target);
        std::string line = "G0";
        axisWords(line, r.target);
        out_.code(line);
        track(r.target);
    }

    void write(const Feed& f)
    {
        checkTarget(f.target);
        std::string line = unitsPerMinute() + "G1";
        axisWords(line, f.target);
        feedWord(line, f.feed);
        out_.code(line);
        track(f.target);
    }

    void write(const FeedInverseTime& f)
    {
        checkTarget(f.target);
        if (!(f.minutes > 0.0) || !std::isfinite(f.minutes)) fail("the duration must be > 0 minutes");
        if (options_.inverseTime) {
            const double rate = 1.0 / f.minutes;
            NumberFormat rateFormat = fmt();
            rateFormat.feedDecimals = options_.inverseTimeDecimals;
            const std::string fw = word('F', rate, rateFormat);
            if (formatNumber(rate, options_.inverseTimeDecimals, true) == "0")
                fail("the move lasts too long for G93 at " + std::to_string(options_.inverseTimeDecimals) +
                     " decimals");
            std::string line = inverseTime_ ? "G1" : "G93 G1";
            inverseTime_ = true;
            feed_.reset();
            axisWords(line, f.target);
            line += ' ';
            line += fw;
            out_.code(line);
            track(f.target);
            return;
        }
        // G94 equivalent: LinuxCNC's feed convention (interpreter.hpp).
        const auto delta = [&](const std::optional<double>& to, const std::optional<double>& from,
                               char axis) -> double {
            if (!to) return 0.0;
            if (!from)
                fail(std::string("the start of axis ") + axis + " is unknown: cannot convert inverse time to a feed");
            return *to - *from;
        };
        const double dx = delta(f.target.x, pos_.x, 'X'), dy = delta(f.target.y, pos_.y, 'Y'),
                     dz = delta(f.target.z, pos_.z, 'Z'), da = delta(f.target.a, pos_.a, 'A');
        const double xyz = std::sqrt(dx * dx + dy * dy + dz * dz);
        const double path = xyz > 0.0 ? xyz : std::abs(da);
        const double feed = path / f.minutes;
        if (formatNumber(feed, fmt().feedDecimals, true) == "0")
            fail("the equivalent feed rounds to 0; post with PostOptions::inverseTime");
        std::string line = unitsPerMinute() + "G1";
        axisWords(line, f.target);
        feedWord(line, feed);
        out_.code(line);
        track(f.target);
    }

    void write(const ArcXY& a)
    {
        if (!pos_.x || !pos_.y) fail("an arc needs a known start point (move X and Y first)");
        std::string line = unitsPerMinute() + (a.clockwise ? "G2" : "G3");
        appendAxis(line, 'X', a.x);
        appendAxis(line, 'Y', a.y);
        appendAxis(line, 'I', a.i);
        appendAxis(line, 'J', a.j);
        feedWord(line, a.feed);
        out_.code(line);
        pos_.x = a.x;
        pos_.y = a.y;
    }

    void write(const Dwell& d)
    {
        if (!(d.seconds >= 0.0)) fail("a dwell must last >= 0 s");
        out_.code("G4 " + word('P', d.seconds, fmt()));
    }

    void write(const Pause& p) { writer_.pause(out_, p); }

    void write(const End& e)
    {
        out_.code("M5");
        std::string line = "G0";
        appendAxis(line, 'Z', e.retractZ);
        out_.code(line);
        pos_.z = e.retractZ;
        out_.code(writer_.traits().programEnd);
    }

    const DialectWriter& writer_;
    PostOptions options_;
    PostOutput out_;
    std::size_t index_ = 0;
    AxisTargets pos_;
    bool inverseTime_ = false;        // G93 in effect (the preamble sets G94)
    std::optional<std::string> feed_; // last F word in G94, reset by a mode switch
};

} // namespace

std::string post(const Program& program, Dialect dialect, const PostOptions& options)
{
    return Engine(dialectWriter(dialect), options).run(program);
}

} // namespace fresa::gcode
