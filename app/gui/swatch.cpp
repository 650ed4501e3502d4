// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/swatch.hpp"

#include <QColor>
#include <QPainter>
#include <QPixmap>

namespace fresa::app {

QIcon swatchIcon(std::uint8_t r, std::uint8_t g, std::uint8_t b)
{
    QPixmap pixmap(14, 14);
    pixmap.fill(Qt::transparent);
    QPainter painter(&pixmap);
    painter.setRenderHint(QPainter::Antialiasing);
    painter.setPen(QColor(60, 60, 60));
    painter.setBrush(QColor(r, g, b));
    painter.drawRoundedRect(QRectF(1.5, 1.5, 11, 11), 2, 2);
    return QIcon(pixmap);
}

} // namespace fresa::app
