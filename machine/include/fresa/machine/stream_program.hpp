// Fresa — a G-code program read for streaming: its lines, its header, its pause messages.
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// What `fresa send` and the GUI's Machine workspace both need from a program file before
// they send it (issue 6): the cleaned lines (prepareProgram), the leading comment block
// (Fresa's programs put the setup sheet's mounting and zero instructions there, shown to
// the operator before the program starts), and the "(MSG, ...)" text of each M0 pause (the
// tool to put in). Programs Fresa wrote for another controller (UCCNC, LinuxCNC) are
// refused here, before anything is sent.
#pragma once

#include "fresa/machine/grbl_streamer.hpp"

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace fresa::machine {

struct StreamProgram {
    std::vector<StreamLine> lines;   ///< prepareProgram's lines, at least one
    std::vector<std::string> header; ///< the comment lines before the first command (at most 40)
};

/// Reads `text` (`name` for messages). Throws core::InputError(name, ...) for a program
/// whose header says Fresa wrote it for UCCNC or LinuxCNC, for one with nothing to send,
/// and for the lines prepareProgram refuses.
StreamProgram readStreamProgram(std::string_view text, const std::string& name);

/// The text of the last "(MSG, ...)" comment on source lines 1..line (the message of the M0
/// on `line`), "" when there is none.
std::string pauseMessage(std::string_view text, std::int64_t line);

} // namespace fresa::machine
