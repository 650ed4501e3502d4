// Fresa — the one QApplication of the fresa_app_tests process (widgets need a QApplication,
// not a QCoreApplication, and a process may hold only one). The "offscreen" platform
// unless QT_QPA_PLATFORM says otherwise, so the tests need no display.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include <QApplication>
#include <QByteArray>

namespace fresa::test {

inline QApplication& qtTestApp()
{
    static int argc = 1;
    static char name[] = "fresa_app_tests";
    static char* argv[] = {name, nullptr};
    if (qEnvironmentVariableIsEmpty("QT_QPA_PLATFORM")) qputenv("QT_QPA_PLATFORM", QByteArray("offscreen"));
    // Never destroyed: at exit, a static QApplication would tear down after VTK's and the
    // GL driver's statics and crash in Qt's post routines (seen with the xcb platform and a
    // VTK view in the process). The process ends right after the tests anyway.
    static QApplication* instance = new QApplication(argc, argv);
    return *instance;
}

} // namespace fresa::test
