// Fresa — the "Simulate" side panel for the job on screen: the verification (cam::runVerify,
// the code of `fresa verify`, with its parameters as editors from cam::verifyParamTable())
// run off the UI thread with progress and Cancel; its summary, the findings list and a
// read-only G-code view (a finding's line highlighted); and the playback of the whole job on
// a coarse tri-dexel stock (slider over every setup's blocks, play / pause, speed). It drives
// the Simulate scene of a ModelView: the verified part coloured by deviation with its scale,
// or the playback stock turned by A with the cutter over it, and the finding marker.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "gui/param_editors.hpp"
#include "gui/progress_widget.hpp"
#include "gui/simulate_playback.hpp"
#include "gui/simulate_worker.hpp"

#include "fresa/cam/verify.hpp"

#include <QElapsedTimer>
#include <QTemporaryDir>
#include <QWidget>

#include <cstddef>
#include <memory>
#include <optional>
#include <string>

class QComboBox;
class QLabel;
class QPlainTextEdit;
class QPushButton;
class QRadioButton;
class QSlider;
class QTimer;
class QToolButton;
class QTreeWidget;

namespace fresa::app {

struct JobOutcome;
class ModelView;

class SimulatePanel final : public QWidget {
    Q_OBJECT
public:
    /// `view` (not owned, must outlive the panel) gets the Simulate scene.
    explicit SimulatePanel(ModelView* view, QWidget* parent = nullptr);
    ~SimulatePanel() override;

    /// The job now on screen: drops every earlier result (a running verification or
    /// preparation is cancelled and its result dropped) and starts preparing this one in
    /// the background (staging it with exportJobFolder into the panel's temporary folder,
    /// cam::readVerifyInput, the interpreter): prepared() or prepareFailed() follows. Null:
    /// clearJob(). `job` must not change while it is shown.
    void setJob(std::shared_ptr<const JobOutcome> job);
    /// No job (a new model or plan): nothing shown, nothing running.
    void clearJob();

    /// Starts the verification of the prepared job with the editors' parameters (returns
    /// its progress), or, while the job is still being prepared, as soon as it is (returns
    /// null). Null too, and nothing starts, without a job or with a bad parameter
    /// (verifyFailed then says why). A running verification is cancelled first.
    std::shared_ptr<QtProgress> verify();
    /// Cancels the preparation and the verification (Cancel button); verifyCancelled follows.
    void cancel();
    /// Shows a verification read back from a folder (cam::readVerifyReport: a project's
    /// verify/) for the job on screen, as if it had just been run: its parameters in the
    /// editors, the summary, the findings and the deviation map (when `report` carries one
    /// value per vertex of the job's model; else the part is grey). While the job is still
    /// being prepared it is shown as soon as it is; a later setJob or clearJob drops it.
    /// verificationRestored() follows (not verified(): nothing new was computed). Without a
    /// job, nothing happens and false is returned.
    bool restoreVerification(cam::VerifyReport report);
    bool preparing() const { return preparer_.busy(); }
    bool verifying() const { return verifier_.busy() || pendingVerify_; }
    bool hasJob() const { return job_ != nullptr; }

    /// The verification parameters as the editors show them (GUI default resolution 0.2 mm,
    /// for speed; the rest as cam::VerifyParams). Throws core::UsageError for a bad value.
    cam::VerifyParams verifyParams() const;
    /// Sets an editor (verify parameter names, or "playback-cell", mm, in [0.1, 5]); false
    /// for an unknown name, core::UsageError for a value out of range.
    bool setValue(const std::string& name, const std::string& text);
    QWidget* editor(const std::string& name) const;

    std::shared_ptr<const SimulationInput> input() const { return input_; }
    std::shared_ptr<const VerifyOutcome> verification() const { return outcome_; }

    /// Playback over the prepared job's steps (SimulationInput::steps): positions
    /// 0..positionCount(). seek() moves the slider and the tool at once and asks the stock
    /// worker to follow (frames arrive as playbackFrame()).
    std::size_t positionCount() const;
    std::size_t position() const { return position_; }
    void seek(std::size_t position);
    void play();
    void pause();
    bool playing() const;
    /// Steps a second while playing (> 0).
    void setSpeed(double stepsPerSecond);
    /// The last stock frame shown (null before the first).
    std::shared_ptr<const PlaybackFrame> lastFrame() const { return frame_; }

    /// Findings listed (VerifyResult::findings) and the one selected (-1: none).
    int findingCount() const;
    int selectedFinding() const;
    /// Selects finding `row` as a click does: its program in the G-code view with its line
    /// highlighted and scrolled to, the marker at finding.where (when it has one) and the
    /// playback slider at that block. False when out of range.
    bool selectFinding(int row);
    /// The G-code view: which setup's program (0-based into the input's setups, -1: none)
    /// and the highlighted line (1-based, 0: none).
    int shownProgram() const { return shownProgram_; }
    int highlightedLine() const { return highlightedLine_; }

Q_SIGNALS:
    /// A long step started (for the status-bar ProgressWidget::track) / ended (finish()).
    void progressStarted(std::shared_ptr<fresa::app::QtProgress> progress, const QString& what);
    void progressEnded();
    void prepared();
    void prepareFailed(const QString& message);
    void verified();
    void verificationRestored();
    void verifyFailed(const QString& message);
    void verifyCancelled();
    /// A stock frame of the playback was shown.
    void playbackFrame(std::size_t position);

private:
    void startVerify();
    void onPrepared(const std::shared_ptr<SimulationInput>& input);
    void onVerified(const std::shared_ptr<VerifyOutcome>& outcome);
    void showVerification(std::shared_ptr<const VerifyOutcome> outcome, const QString& status);
    void applyRestored();
    void showSummary();
    void showPose();
    void showProgram(int setup, int line);
    void setLayer(bool playback);
    void restartPlayback();
    void tick();
    void updateState();
    PlaybackParams playbackParams() const;

    ModelView* view_;
    QTemporaryDir stage_;  ///< where the jobs are staged (each in a folder of its own)
    std::shared_ptr<const JobOutcome> job_;
    std::uint64_t jobId_ = 0;
    std::shared_ptr<const SimulationInput> input_;
    std::shared_ptr<const VerifyOutcome> outcome_;
    std::shared_ptr<const PlaybackFrame> frame_;
    std::shared_ptr<QtProgress> prepareProgress_, verifyProgress_;
    bool pendingVerify_ = false;
    std::optional<cam::VerifyReport> pendingRestore_;  ///< restoreVerification before the job was prepared
    std::size_t position_ = 0;
    double speed_ = 200.0;
    double playhead_ = 0.0;  ///< fractional position while playing
    QElapsedTimer clock_;
    int shownProgram_ = -1;
    int highlightedLine_ = 0;

    ParamEditors verifyEditors_;
    ParamEditors playbackEditors_;
    QPushButton* verifyButton_;
    QPushButton* cancelButton_;
    QLabel* status_;
    QLabel* summary_;
    QTreeWidget* findings_;
    QRadioButton* showPart_;
    QRadioButton* showPlayback_;
    QLabel* playbackLabel_;
    QSlider* slider_;
    QToolButton* playButton_;
    QComboBox* speedBox_;
    QPlainTextEdit* gcode_;
    QTimer* timer_;

    // Declared last: destroyed first, so no worker thread outlives what it posts to.
    PrepareWorker preparer_;
    VerifyWorker verifier_;
    PlaybackWorker playback_;
};

} // namespace fresa::app
