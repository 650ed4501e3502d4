// SPDX-License-Identifier: GPL-3.0-or-later
// Programs read for streaming (stream_program.hpp).
#include "fresa/machine/stream_program.hpp"

#include "fresa/core/error.hpp"

#include <algorithm>

namespace fresa::machine {

StreamProgram readStreamProgram(std::string_view text, const std::string& name)
{
    for (const std::string_view other : {std::string_view("UCCNC"), std::string_view("LinuxCNC")}) {
        const std::size_t at = text.find(std::string("(Fresa G-code for ") + std::string(other));
        if (at != std::string_view::npos && at < 400)
            throw core::InputError(name, "this program was written for " + std::string(other) +
                                             "; make the job for a GRBL controller (post grblhal: fresa job ... "
                                             "--post grblhal, or the Toolpaths workspace) or load it in that "
                                             "controller's own software");
    }
    StreamProgram p;
    p.lines = prepareProgram(text, name);
    if (p.lines.empty()) throw core::InputError(name, "no G-code lines to send");
    std::size_t pos = 0;
    while (pos < text.size() && p.header.size() < 40) {
        const std::size_t end = std::min(text.find('\n', pos), text.size());
        std::string l(text.substr(pos, end - pos));
        if (!l.empty() && l.back() == '\r') l.pop_back();
        pos = end + 1;
        if (l.empty() || l == "%") continue;
        if (l.front() != '(') break;
        p.header.push_back(std::move(l));
    }
    return p;
}

std::string pauseMessage(std::string_view text, std::int64_t line)
{
    std::string msg;
    std::int64_t n = 0;
    std::size_t pos = 0;
    while (pos <= text.size() && n < line) {
        const std::size_t end = std::min(text.find('\n', pos), text.size());
        ++n;
        const std::string_view l = text.substr(pos, end - pos);
        if (const auto k = l.find("(MSG,"); k != std::string_view::npos) {
            const auto close = l.find(')', k);
            msg = std::string(l.substr(k + 5, close == std::string_view::npos ? std::string_view::npos : close - k - 5));
            msg.erase(0, msg.find_first_not_of(' ') == std::string::npos ? msg.size() : msg.find_first_not_of(' '));
        }
        pos = end + 1;
    }
    return msg;
}

} // namespace fresa::machine
