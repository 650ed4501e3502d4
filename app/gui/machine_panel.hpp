// Fresa — the "Machine" side panel: connect to a GRBL/grblHAL controller (port, TCP, built-in simulator), 4-axis DRO, jog, job streaming with progress, overrides, console.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Groups, top to bottom (issue 7, Machine workspace):
// - Connection: "Built-in simulator", "Serial port" (machine::listSerialPorts, baud) or
//   "TCP" (host:port); Connect/Disconnect; after a lost link, the last acknowledged line
//   and Reconnect.
// - Position: the controller state, a DRO of X Y Z A in work and machine coordinates
//   (mm for X Y Z, degrees for A), a Zero button per axis (G10 L20 P0), feed, spindle,
//   overrides and buffer from the status reports.
// - Jog: X± Y± Z± A± by the chosen step (mm or degrees) at the chosen feed, or
//   continuously while a button is held (jog cancel 0x85 on release); Home ($H), Unlock
//   ($X), Zero all. Keys while the panel has focus: arrows X/Y, Page Up/Down Z,
//   Ctrl+Left/Right A, Escape jog cancel.
// - Job: open a G-code file or pick a program of the exported job folder; Check ($C run),
//   Check first, Start, Pause, Resume, Stop; progress, current line, ETA.
// - Overrides: feed and spindle 10..200 % (sent as GRBL's reset and ±10/±1 steps), rapid
//   100/50/25 %.
// - Console: the raw traffic, capped at 2000 lines; a command line.
// On error:N mid-job the panel asks "continue or stop"; on an alarm it shows the alarm's
// text and what to do. With `interactive` false (tests, screenshots) no dialog opens: the
// prompt text is kept (pendingErrorPrompt) and signalled, and answerErrorPrompt() replies.
#pragma once

#include "gui/machine_worker.hpp"

#include <QString>
#include <QWidget>

#include <array>
#include <optional>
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
class QStackedWidget;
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
    bool jobActive() const { return jobRunning_ || snapshot_.busy; }

    /// Loads a G-code file as the job (machine::prepareProgram). Returns "" or the error
    /// (also shown under the job buttons).
    QString openProgram(const QString& path);
    /// The same from text; `name` is shown and used in messages.
    QString setProgram(const QString& name, const QString& text);
    /// Lists the G-code programs (*.nc *.ngc *.gcode *.tap *.cnc) of `dir` (an exported job
    /// folder) in the Programs chooser; "" clears it.
    void setJobFolder(const QString& dir);
    /// Job lines loaded (0 = none).
    std::size_t programLines() const { return program_.size(); }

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
    QString pendingErrorPrompt() const { return pendingPrompt_; }
    /// Continue with the next line (true) or stop the job (false).
    void answerErrorPrompt(bool continueJob);
    /// The text of the last alarm shown ("" when none).
    QString lastAlarm() const { return lastAlarm_; }

Q_SIGNALS:
    /// An error:N stopped the job; `text` is the question (answer with answerErrorPrompt).
    void errorPrompted(const QString& text);
    void alarmShown(const QString& text);
    /// A status snapshot was shown in the DRO.
    void statusShown();
    void linkChanged(bool connected);
    void jobEnded(fresa::machine::StreamState state, const QString& message);
    /// The check run ended: `errors` rejected lines ("" list = clean).
    void checkEnded(const QStringList& errors);
    /// The tool's machine position (mm, mm, mm, degrees) from the latest status report, for
    /// a marker in the 3D view.
    void toolPosition(double x, double y, double z, double a);

private:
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
    void setProgramLines(const QString& name, std::vector<machine::StreamLine> lines);
    double jogStepSize() const;

    bool interactive_;
    MachineWorker worker_;
    MachineSnapshot snapshot_;
    MachineJobProgress progress_;
    std::vector<machine::StreamLine> program_;
    QString programName_;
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
