// Fresa — the QApplication and the waiting loop of the tests that drive the real window
// (fresa_gui_workflow_tests, run under xvfb-run: the 3D view needs a GL context).
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "gui/model_view.hpp"

#include "test_support.hpp"

#include <QApplication>
#include <QByteArray>
#include <QElapsedTimer>

#include <functional>

namespace fresa::test {

/// The process's one QApplication, made on first use (never destroyed: see qt_test_app.hpp).
/// The window finds the source tree's machine profiles and tools (FRESA_RESOURCES).
inline QApplication& windowTestApp()
{
    static int argc = 1;
    static char name[] = "fresa_gui_workflow_tests";
    static char* argv[] = {name, nullptr};
    static QApplication* instance = []() -> QApplication* {
        if (auto* existing = qobject_cast<QApplication*>(QCoreApplication::instance())) return existing;
        if (qEnvironmentVariableIsEmpty("FRESA_RESOURCES"))
            qputenv("FRESA_RESOURCES", QByteArray::fromStdString((sourceDir() / "resources").string()));
        app::ModelView::installDefaultSurfaceFormat();  // before the QApplication (VTK's GL 3.2 core)
        return new QApplication(argc, argv);
    }();
    return *instance;
}

/// Runs the event loop until `done` or the timeout; returns done().
inline bool waitUntil(const std::function<bool()>& done, int timeoutMs = 300000)
{
    QElapsedTimer timer;
    timer.start();
    while (!done() && timer.elapsed() < timeoutMs) QCoreApplication::processEvents(QEventLoop::AllEvents, 20);
    return done();
}

} // namespace fresa::test
