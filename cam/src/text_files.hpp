// Fresa cam (private) — the small text-file helpers of the job and verification outputs.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "fresa/core/error.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace fresa::cam::detail {

/// The file's bytes; core::InputError naming it when it cannot be read.
inline std::string readText(const std::filesystem::path& file)
{
    std::ifstream in(file, std::ios::binary);
    if (!in) throw core::InputError(file, "cannot be read");
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

/// `text` (the bytes of `file`) parsed as JSON; core::InputError naming the file otherwise.
inline nlohmann::json parseJson(const std::string& text, const std::filesystem::path& file)
{
    try {
        return nlohmann::json::parse(text);
    } catch (const nlohmann::json::parse_error& e) {
        throw core::InputError(file, std::string("not valid JSON: ") + e.what());
    }
}

/// `text` with < > & " escaped for HTML text and attributes.
inline std::string htmlEscape(const std::string& text)
{
    std::string out;
    out.reserve(text.size());
    for (char c : text) {
        switch (c) {
        case '<': out += "&lt;"; break;
        case '>': out += "&gt;"; break;
        case '&': out += "&amp;"; break;
        case '"': out += "&quot;"; break;
        default: out += c;
        }
    }
    return out;
}

} // namespace fresa::cam::detail
