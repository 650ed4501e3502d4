// Fresa — the Simulate workspace's background work: staging a job for verification, the
// verification itself (cam::runVerify, the code of `fresa verify`) and the move timeline
// that the playback steps through. Same split as JobWorker: the workers never touch widgets,
// results come back on the UI thread, and the result of a superseded request is dropped.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "fresa/cam/dexel_stock.hpp"
#include "fresa/cam/verify.hpp"
#include "fresa/gcode/interpreter.hpp"
#include "gui/background_jobs.hpp"
#include "gui/progress_widget.hpp"

#include <QObject>
#include <QString>

#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace fresa::app {

struct JobOutcome;

/// One playback step: the consecutive motion moves of one G-code block (a line of a G2/G3
/// is many chords, a G1 one move) of one setup.
struct SimulationStep {
    int setup = 0;                ///< 0-based index into SimulationInput::input.setups
    int line = 0;                 ///< 1-based line of the block in that setup's program
    std::size_t firstMove = 0;    ///< [firstMove, endMove) in SimulationInput::moves
    std::size_t endMove = 0;
};

/// Where the machine is after a number of steps.
struct SimulationPose {
    int setup = 0;                ///< 0-based
    int line = 0;                 ///< 1-based line of the last step done (0: none yet)
    gcode::Vec4 position;         ///< work coordinates, mm and degrees (the program's own numbers)
    int tool = 0;                 ///< tool in the spindle (0: none)
};

/// A job made ready for verification and playback: the verify input exactly as `fresa
/// verify` reads it from the exported job folder, each program's text, and the canonical
/// motion moves of all setups in machining order (the mold, cut from its own block, is not
/// in a verification and not here either).
struct SimulationInput {
    cam::VerifyInput input;
    std::vector<std::string> programText;  ///< per setup, the program file's text
    std::vector<gcode::Move> moves;        ///< Rapid, Home, Feed and ArcFeed moves only
    std::vector<SimulationStep> steps;     ///< all setups, in order
    /// setupFirstStep[s] = first step of setup s; setupFirstStep[setups] = steps.size().
    std::vector<std::size_t> setupFirstStep;
    double chordTolerance = 0.01;          ///< mm, the arcs' chords and the cuts' helix steps
    std::uint64_t jobId = 0;               ///< the id passed to PrepareWorker::run
    double seconds = 0.0;                  ///< wall-clock time of the staging and reading

    /// Steps 0..steps.size(): the pose after `position` steps (0: the park position the
    /// first setup starts from, as verification parks it).
    SimulationPose poseAt(std::size_t position) const;
    /// The setup (0-based) that the step at `position` belongs to (the last setup at the end).
    int setupAt(std::size_t position) const;
    /// The playback position that has just done the first step of `setup` (0-based) at or
    /// after `line`, i.e. the tool at that block's end; setupFirstStep[setup] when the
    /// setup has no motion at or after the line. Precondition: setup in range.
    std::size_t positionOfLine(int setup, int line) const;
    /// The tool of job.json with number `id`, or null.
    const cam::VerifyTool* tool(int id) const;
};

/// Stock frame -> work coordinates of `setup` with the rotary axis at `aDeg` (dexel_stock.hpp
/// and verify.hpp): side setups p_w = Rx(aDeg) p_s, end setups p_w = rotation p_s + offset
/// (A does not turn the stock there: the end setups are 3-axis on the unclamped part).
Eigen::Isometry3d stockToWork(const cam::VerifySetup& setup, double aDeg);

/// Removes the material that `move` (one of SimulationInput::moves of `setup`) cuts, in that
/// setup's frame, as runVerify does: a side setup cuts with A interpolated, an end setup in
/// its fixed frame. Moves without length or with a tool job.json does not list cut nothing.
/// Returns the removed volume, mm^3.
double cutSimulationMove(cam::DexelStock& stock, const SimulationInput& in, const cam::VerifySetup& setup,
                         const gcode::Move& move);

/// Stages `outcome` with exportJobFolder into a fresh folder under `stageRoot` (removed
/// again before returning), reads it back with cam::readVerifyInput (the machine profile is
/// the job's own, outcome.request.machine), keeps each program's text, and runs every
/// program through gcode::interpret chained from setup to setup from the same park position
/// as runVerify (`parkHeight` mm above the stock's top, work X = Y = 0, A as the previous
/// program left it; arcs in chords of `chordTolerance` mm). Progress stages "staging the job",
/// "reading the programs"; cancellable. Throws what those throw (core::InputError for a job
/// the post cannot write, e.g. GRBL 1.1 with side setups).
std::shared_ptr<SimulationInput> prepareSimulation(const JobOutcome& outcome, const std::filesystem::path& stageRoot,
                                                   double chordTolerance, double parkHeight, core::Progress& progress);

/// A finished verification and what the view needs besides it.
struct VerifyOutcome {
    std::shared_ptr<const SimulationInput> input;
    cam::VerifyParams params;
    cam::VerifyResult result;
    /// Per vertex of result.simulated: the signed deviation (mm, > 0 leftover, < 0 gouge) of
    /// the nearest model vertex (transferDeviation): the figures' own numbers on the part.
    std::vector<double> partDeviation;
    double seconds = 0.0;  ///< wall-clock time of runVerify
};

/// For each vertex of `part` the value of the nearest vertex of `model` (uniform grid
/// search, exact nearest; ties go to the lower index): deviation has one value per model
/// vertex. Deterministic. Empty model -> all 0.
std::vector<double> transferDeviation(const core::Mesh& model, const std::vector<double>& deviation,
                                      const core::Mesh& part);

/// Runs prepareSimulation off the UI thread.
class PrepareWorker final : public QObject {
    Q_OBJECT
public:
    explicit PrepareWorker(QObject* parent = nullptr);
    ~PrepareWorker() override;  ///< cancels and joins

    /// Cancels any earlier run and starts a new one; `outcome` must not change while it runs.
    /// Exactly one of finished/failed/cancelled follows unless a newer run() or invalidate()
    /// supersedes it.
    std::shared_ptr<QtProgress> run(std::shared_ptr<const JobOutcome> outcome, const std::filesystem::path& stageRoot,
                                    std::uint64_t jobId, double chordTolerance, double parkHeight);
    void invalidate();
    bool busy() const { return jobs_.busy(); }

Q_SIGNALS:
    void finished(std::shared_ptr<fresa::app::SimulationInput> input);
    void failed(const QString& message);
    void cancelled();

private:
    BackgroundJobs jobs_;
};

/// Runs cam::runVerify off the UI thread (and the deviation transfer to the simulated part).
class VerifyWorker final : public QObject {
    Q_OBJECT
public:
    explicit VerifyWorker(QObject* parent = nullptr);
    ~VerifyWorker() override;  ///< cancels and joins

    /// As PrepareWorker::run. Parameters out of range come back as failed(message).
    std::shared_ptr<QtProgress> run(std::shared_ptr<const SimulationInput> input, const cam::VerifyParams& params);
    void invalidate();
    bool busy() const { return jobs_.busy(); }

Q_SIGNALS:
    void finished(std::shared_ptr<fresa::app::VerifyOutcome> outcome);
    void failed(const QString& message);
    void cancelled();

private:
    BackgroundJobs jobs_;
};

} // namespace fresa::app
