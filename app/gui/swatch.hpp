// Fresa app — the small colour square shown beside list rows (check problems, charts, operations).
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include <QIcon>

#include <cstdint>

namespace fresa::app {

/// A 14 px rounded square filled with (r, g, b), with a dark grey outline: the same colour
/// as the thing it names in the 3D view.
QIcon swatchIcon(std::uint8_t r, std::uint8_t g, std::uint8_t b);
/// The same for any colour with r, g, b members (core::Rgba, the highlight Colour).
template <class C>
QIcon swatchIcon(const C& c)
{
    return swatchIcon(c.r, c.g, c.b);
}

} // namespace fresa::app
