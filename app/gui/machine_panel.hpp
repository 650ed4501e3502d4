// Fresa — the "Machine" side panel: connect to a GRBL/grblHAL controller (port, TCP, built-in simulator), 4-axis DRO, jog, job streaming with progress, overrides, console.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Always shown, top to bottom (issue 7, Machine workspace):
// - Connection: "Built-in simulator", "Serial port" (machine::listSerialPorts, baud) or
//   "TCP" (host:port); Connect/Disconnect; after a lost link, the last acknowledged line
//   and Reconnect.
// - Position: the controller state, a DRO of X Y Z A in work and machine coordinates
//   (mm for X Y Z, degrees for A), a Zero button per axis (G10 L20 P0), feed, spindle,
//   overrides and buffer from the status reports.
// Then three tabs:
// - Job: the machine profile (resources/machines, default generic-grblhal-4axis); the job:
//   every program of the exported job folder in name order, one of them, or an opened
//   file; Check ($C run), Check first, Start, Pause, Resume, Stop; "from line" (resume);
//   progress, current line, ETA (the time estimate at the profile's limits, after the last
//   acknowledged line); the feed and spindle overrides 10..200 % (sent as GRBL's reset
//   and ±10/±1 steps) and rapid 100/50/25 %.
// - Jog: X± Y± Z± A± by the chosen step (mm or degrees) at the chosen feed, or
//   continuously while a button is held (jog cancel 0x85 on release); Home ($H), Unlock
//   ($X), Zero all. Keys while the panel has focus: arrows X/Y, Page Up/Down Z,
//   Ctrl+Left/Right A, Escape jog cancel.
// - Console: the raw traffic, capped at 2000 lines; a command line.
//
// Start, as `fresa send` does (app/cli/cmd_machine.cpp): every program is interpreted
// (gcode::interpret) and checked by machine::preflight against the profile and what the
// controller told ($I axes, $$ soft limits and travel, the last WCO); a program that does
// not fit is refused with the reasons, nothing is sent; warnings go to the console. The
// programs then stream in order; before each one after the first the panel shows its
// header comments (the setup sheet's mounting and zeroing instructions) and waits for the
// operator. With "from line" N > 0 the resume program (the first, or the one an
// interruption left) starts at N through machine::planResume (its notes are shown first),
// then the later programs follow. After a stop, an alarm, an error stop or a lost link,
// "from line" is pre-filled with the last acknowledged line + 1. Each program's job log
// (machine::JobLog, JSON Lines) is <program>.joblog next to the program file (in the job
// folder for its programs; none for a program given as text).
//
// Prompts: error:N mid-job ("continue or stop"), a program pause (M0 with its "(MSG, ...)"
// comment: "change the tool, then Continue"), and the next program of the job. With
// `interactive` false (tests, screenshots) no dialog opens: the prompt text is kept
// (pendingErrorPrompt, pendingPausePrompt, pendingNextProgramPrompt), signalled, and
// answered through answerErrorPrompt / answerPausePrompt / answerNextProgramPrompt; the
// preflight refusal and the resume notes are signalled and the message shown.
#pragma once

#include "gui/machine_worker.hpp"

#include "fresa/gcode/interpreter.hpp"
#include "fresa/machine/preflight.hpp"
#include "fresa/machine/profile.hpp"

#include <QString>
#include <QStringList>
#include <QWidget>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

class QButtonGroup;
class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QGroupBox;
class QLabel;
class QLineEdit;
class QPlainTextEdit;
class QProgressBar;
class QPushButton;
class QSlider;
class QSpinBox;
class QStackedWidget;
class QTabWidget;
class QTimer;
class QToolButton;

namespace fresa::app {

class MachinePanel final : public QWidget {
    Q_OBJECT
public:
    explicit MachinePanel(bool interactive = true, QWidget* parent = nullptr);
    ~MachinePanel() override;

    MachineWorker& worker() { return worker_; }

    /// Connects as the Connection group would (the group shows `link`'s kind).
    void connectTo(const MachineLink& link);
    /// Connects to the built-in simulator (builtInSimulator()).
    void connectSimulator();
    void disconnectLink();
    /// After a lost link: connects again to the same place. False when there is none.
    bool reconnect();
    bool reconnectOffered() const;
    bool isConnected() const { return worker_.isConnected(); }
    /// A job or check run is streaming (or waiting for its error prompt's answer).
    /// Also true between two programs of a job (waiting for the next one's Start).
    bool jobActive() const { return jobRunning_ || snapshot_.busy || prompt_ == Prompt::NextProgram; }

    /// Loads a G-code file as a one-program job (machine::prepareProgram, interpreted for
    /// preflight and the time estimate). Returns "" or the error (also shown under the job
    /// buttons).
    QString openProgram(const QString& path);
    /// Loads several files as one job, streamed in this order. "" or the first error.
    QString openPrograms(const QStringList& paths);
    /// The same from text; `name` is shown and used in messages. No job log.
    QString setProgram(const QString& name, const QString& text);
    /// Lists the G-code programs (*.nc *.ngc *.gcode *.tap *.cnc) of `dir` (an exported job
    /// folder) in the Programs chooser and loads them all, in name order, as the job; ""
    /// clears it.
    void setJobFolder(const QString& dir);
    /// The job folder the Start button sends ("" none).
    QString jobFolder() const { return jobFolder_; }
    /// Job lines loaded, all programs (0 = none).
    std::size_t programLines() const;
    /// Programs in the job.
    int programCount() const { return static_cast<int>(job_.size()); }

    /// The profile programs are checked against: `name` from the profiles directory.
    /// False (the choice unchanged) when there is no such profile.
    bool setMachineProfile(const QString& name);
    /// Reads the profile list from `machinesDir` (resources/machines); the constructor uses
    /// machine::resourcesDir(). Keeps the chosen profile when it is listed, else takes
    /// generic-grblhal-4axis, else the first.
    void setProfilesDir(const QString& machinesDir);
    QString machineProfileName() const;
    /// The controller facts the preflight uses (from the worker; the WCO from the status).
    machine::ControllerFacts controllerFacts() const;

    /// "From line": 0 = the whole job; N > 0 = resume program resumeProgram() at line N.
    void setResumeLine(std::int64_t line);
    std::int64_t resumeLine() const;
    /// The program (0-based) the resume line applies to.
    int resumeProgram() const { return resumeProgram_; }

    /// Estimated seconds of the whole job (all programs, profile limits), < 0 = no job.
    double estimatedSeconds() const;

    /// The Job buttons. startJob honours the Check first box.
    void startJob();
    void checkJob();
    void pauseJob();
    void resumeJob();
    void stopJob();
    void setCheckFirst(bool on);

    /// The DRO text of `axis` (0..3 = X Y Z A): work (true) or machine coordinates, e.g.
    /// "12.500 mm", "90.000°", "—" before the first report.
    QString axisText(int axis, bool work) const;
    /// The controller state as shown ("Idle", "Run", "Alarm", "Not connected", ...).
    QString stateText() const;
    const MachineSnapshot& snapshot() const { return snapshot_; }
    const MachineJobProgress& progress() const { return progress_; }
    /// The console's text (for tests).
    QString consoleText() const;

    /// The error:N question awaiting an answer ("" when none).
    QString pendingErrorPrompt() const { return prompt_ == Prompt::Error ? pendingPrompt_ : QString(); }
    /// Continue with the next line (true) or stop the job (false).
    void answerErrorPrompt(bool continueJob);
    /// The program-pause (M0) question awaiting an answer ("" when none).
    QString pendingPausePrompt() const { return prompt_ == Prompt::Pause ? pendingPrompt_ : QString(); }
    /// Continue (cycle start) or stop the job.
    void answerPausePrompt(bool continueJob);
    /// The next-program question awaiting an answer ("" when none).
    QString pendingNextProgramPrompt() const { return prompt_ == Prompt::NextProgram ? pendingPrompt_ : QString(); }
    /// Start the next program (true) or end the job here (false).
    void answerNextProgramPrompt(bool start);
    /// The text of the last alarm shown ("" when none).
    QString lastAlarm() const { return lastAlarm_; }

Q_SIGNALS:
    /// An error:N stopped the job; `text` is the question (answer with answerErrorPrompt).
    void errorPrompted(const QString& text);
    /// The controller holds at a program pause; answer with answerPausePrompt.
    void pausePrompted(const QString& text);
    /// A program of the job finished; answer with answerNextProgramPrompt.
    void nextProgramPrompted(const QString& text);
    /// Start refused: the program(s) do not fit the machine; `text` lists the reasons.
    void preflightRefused(const QString& text);
    /// A resumed start: machine::planResume's notes, shown before it starts.
    void resumePlanned(const QStringList& notes);
    /// Every program of the job finished.
    void jobCompleted();
    void alarmShown(const QString& text);
    /// A status snapshot was shown in the DRO.
    void statusShown();
    void linkChanged(bool connected);
    void jobEnded(fresa::machine::StreamState state, const QString& message);
    /// The check run ended: `errors` rejected lines ("" list = clean).
    void checkEnded(const QStringList& errors);
    /// The tool tip's work position (mm, mm, mm, degrees: the program's own coordinates,
    /// machine position minus WCO) from the latest status report, for a marker in the 3D
    /// view.
    void toolPosition(double x, double y, double z, double a);

private:
    /// One program of the job.
    struct Program {
        QString name;
        QString path;          ///< "" for text given by setProgram
        std::string text;
        std::vector<machine::StreamLine> lines;
        QStringList header;    ///< the leading comment lines (setup sheet summary)
        gcode::InterpretResult moves;
        std::vector<double> secondsAfterLine; ///< [source line] -> estimated seconds after it
    };
    struct RunStep {
        std::size_t program = 0;
        bool check = false;
    };
    enum class Prompt { None, Error, Pause, NextProgram };

    QWidget* makeConnectionGroup();
    QWidget* makePositionGroup();
    QWidget* makeJogGroup();
    QWidget* makeJobGroup();
    QWidget* makeOverrideGroup();
    QWidget* makeConsoleGroup();
    void installShortcuts();
    void refreshPorts();
    void onConnectClicked();
    void onConnected(const QString& description, const QString& controller);
    void onConnectFailed(const QString& message);
    void onDisconnected(const QString& message, qint64 lastAck, const QString& job, bool byUser);
    void onStatus(const MachineSnapshot& snapshot);
    void onProgress(const MachineJobProgress& progress);
    void onErrorPrompt(const MachineJobError& error);
    void onAlarm(int code, const QString& text);
    void onJobEnded(machine::StreamState state, const QString& message);
    void onCheckFinished(const QStringList& errors, bool complete);
    void appendConsole(const QStringList& lines);
    void showMessage(const QString& text, bool error);
    void jogStep(int axis, int sign);
    void jogPress(int axis, int sign);
    void jogRelease();
    void updateButtons();
    static Program loadProgram(const QString& name, const QString& path, std::string text);
    void setJob(std::vector<Program> job);
    void estimate(Program& p) const;
    /// Starts the run: steps over the programs (checks and/or cuts).
    void beginRun(bool checkOnly);
    void runStep();
    void onControllerHeld(qint64 line);
    void suggestResume(std::int64_t lastAck);
    void updateResumeLabel();
    void showEta();
    double jobSecondsFrom(std::size_t program) const;
    double jogStepSize() const;

    bool interactive_;
    MachineWorker worker_;
    MachineSnapshot snapshot_;
    MachineJobProgress progress_;
    std::vector<Program> job_;
    QString programName_; ///< the program streaming now (or the job's first)
    std::optional<machine::MachineProfile> profile_;
    QString profilesDir_;
    machine::ControllerFacts facts_;
    std::vector<RunStep> steps_;
    std::size_t stepIndex_ = 0;
    std::vector<std::vector<machine::StreamLine>> runLines_; ///< per program: what this run sends
    int resumeProgram_ = 0;
    bool lastCheckFailed_ = false;
    Prompt prompt_ = Prompt::None;
    std::optional<MachineLink> lastLink_;
    bool lost_ = false;
    bool connecting_ = false;
    bool jobRunning_ = false;
    bool continuousJogging_ = false;
    QString pendingPrompt_;
    QString lastAlarm_;

    // Connection.
    QComboBox* linkKind_ = nullptr;
    QStackedWidget* linkPages_ = nullptr;
    QComboBox* ports_ = nullptr;
    QComboBox* baud_ = nullptr;
    QLineEdit* tcp_ = nullptr;
    QPushButton* connect_ = nullptr;
    QLabel* linkLabel_ = nullptr;
    QLabel* lostLabel_ = nullptr;
    QPushButton* reconnect_ = nullptr;
    // Position.
    QLabel* state_ = nullptr;
    std::array<QLabel*, 4> work_{};
    std::array<QLabel*, 4> machinePos_{};
    std::array<QToolButton*, 4> zero_{};
    QLabel* feedSpeed_ = nullptr;
    // Jog.
    QGroupBox* jogBox_ = nullptr;
    QComboBox* step_ = nullptr;
    QDoubleSpinBox* jogFeed_ = nullptr;
    QCheckBox* continuous_ = nullptr;
    std::vector<QToolButton*> jogButtons_;
    QPushButton* home_ = nullptr;
    QPushButton* unlock_ = nullptr;
    QPushButton* zeroAll_ = nullptr;
    // Job.
    QTabWidget* tabs_ = nullptr;
    QComboBox* profiles_ = nullptr;
    QSpinBox* fromLine_ = nullptr;
    QLabel* resumeLabel_ = nullptr;
    QLabel* etaLabel_ = nullptr;
    QPushButton* open_ = nullptr;
    QComboBox* programs_ = nullptr;
    QString jobFolder_;
    QLabel* programLabel_ = nullptr;
    QCheckBox* checkFirst_ = nullptr;
    QPushButton* check_ = nullptr;
    QPushButton* start_ = nullptr;
    QPushButton* pause_ = nullptr;
    QPushButton* resume_ = nullptr;
    QPushButton* stop_ = nullptr;
    QProgressBar* bar_ = nullptr;
    QLabel* lineLabel_ = nullptr;
    QLabel* message_ = nullptr;
    // Overrides.
    QSlider* feedOv_ = nullptr;
    QSlider* spindleOv_ = nullptr;
    QLabel* feedOvLabel_ = nullptr;
    QLabel* spindleOvLabel_ = nullptr;
    QButtonGroup* rapidOv_ = nullptr;
    QTimer* ovTimer_ = nullptr;
    // Console.
    QPlainTextEdit* console_ = nullptr;
    QLineEdit* commandLine_ = nullptr;
};

} // namespace fresa::app
