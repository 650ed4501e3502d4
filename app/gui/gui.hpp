// Fresa — entry point of the desktop app (the only Qt/VTK code lives under app/gui).
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace fresa::app {

struct GuiOptions {
    std::string openFile;     ///< model to open at start ("" for none)
    std::string screenshot;   ///< if set: render the window, save this PNG, exit
    int width = 1400;         ///< window size in pixels
    int height = 900;
    /// Workspace shown at start: "" or "model" (the mesh check), "plan", "toolpaths",
    /// "simulate", "machine".
    /// Another name makes runGui print an error and return 2.
    std::string workspace;
    /// After the model is open, run the plan (with the Plan panel's defaults plus
    /// `planOverrides`) and wait for it; in screenshot mode the screenshot is taken once
    /// the plan is shown. Implies workspace "plan" when `workspace` is empty. With
    /// workspace "toolpaths": the plan, then the toolpaths (the Toolpaths panel's defaults
    /// plus `jobOverrides`), and the screenshot once they are shown; with "simulate" the
    /// verification too (the Simulate panel's defaults). Needs `openFile`
    /// (runGui returns 2 otherwise); a plan or job that fails gives exit code 1.
    bool runPlan = false;
    /// Plan parameters as (flag name, value text), e.g. {"axis-candidates", "100"}, applied
    /// to the Plan panel in order before the run; an unknown name or bad value makes runGui
    /// print the error and return 2.
    std::vector<std::pair<std::string, std::string>> planOverrides;
    /// Job parameters as (flag name, value text), e.g. {"grid-cell", "0.5"}, applied to the
    /// Toolpaths panel like planOverrides (cam::jobParameterInfos names); errors return 2.
    std::vector<std::pair<std::string, std::string>> jobOverrides;
    /// With --run in the toolpaths workspace: the setup (1-based, as in the programs'
    /// NN- prefix) the view shows for the screenshot; 0: the first. A number beyond the
    /// job's setups prints an error and gives exit code 2.
    int setup = 0;
    /// Connect the Machine workspace to the built-in simulated controller at start; in
    /// screenshot mode the screenshot waits for its first position report (exit code 1
    /// when the connection fails).
    bool machineSim = false;
    /// With --run in screenshot mode: measure the UI event loop's responsiveness while the
    /// plan (and the toolpaths) run in the background and print it on stdout: a 10 ms
    /// timer's worst and 99th-percentile lateness (issue 7's benchmark: < 50 ms).
    bool latencyReport = false;
};

/// Runs the Qt application. Returns the process exit code (0 ok, 1 bad input such as an
/// unreadable model in --screenshot mode, or a failed --run plan; 2 bad options).
int runGui(int argc, char** argv, const GuiOptions& options);

} // namespace fresa::app
