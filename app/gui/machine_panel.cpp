// SPDX-License-Identifier: GPL-3.0-or-later
// The Machine workspace's side panel (see machine_panel.hpp).
#include "gui/machine_panel.hpp"

#include "fresa/core/error.hpp"
#include "fresa/gcode/parser.hpp"
#include "fresa/gcode/time_estimate.hpp"
#include "fresa/machine/grbl_codes.hpp"
#include "fresa/machine/resume.hpp"
#include "fresa/machine/serial_ports.hpp"
#include "fresa/machine/stream_program.hpp"

#include <QButtonGroup>
#include <QCheckBox>
#include <QComboBox>
#include <QDir>
#include <QDoubleSpinBox>
#include <QFile>
#include <QFileDialog>
#include <QFileInfo>
#include <QFontDatabase>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QKeyEvent>
#include <QLabel>
#include <QLineEdit>
#include <QMessageBox>
#include <QPlainTextEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QScrollArea>
#include <QScrollBar>
#include <QSettings>
#include <QShortcut>
#include <QSlider>
#include <QSpinBox>
#include <QStackedWidget>
#include <QTabWidget>
#include <QTimer>
#include <QToolButton>
#include <QVBoxLayout>

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace fresa::app {

namespace m = fresa::machine;

namespace {

constexpr int kConsoleMaxLines = 2000;
const char* const kAxisNames[4] = {"X", "Y", "Z", "A"};

QString formatAxis(double value, int axis)
{
    if (std::abs(value) < 0.0005) value = 0.0; // no "-0.000"
    const QString number = QString::number(value, 'f', 3);
    return axis == 3 ? number + QStringLiteral("°") : number + QStringLiteral(" mm");
}

/// The colour of the state label per controller state.
QString stateStyle(m::MachineState s)
{
    switch (s) {
    case m::MachineState::Idle: return QStringLiteral("background:#2e7d32;color:white;");
    case m::MachineState::Run:
    case m::MachineState::Jog:
    case m::MachineState::Home: return QStringLiteral("background:#1565c0;color:white;");
    case m::MachineState::Hold:
    case m::MachineState::Door:
    case m::MachineState::Tool: return QStringLiteral("background:#ef6c00;color:white;");
    case m::MachineState::Alarm: return QStringLiteral("background:#c62828;color:white;");
    case m::MachineState::Check: return QStringLiteral("background:#6a1b9a;color:white;");
    default: return QStringLiteral("background:#757575;color:white;");
    }
}

} // namespace

MachinePanel::MachinePanel(bool interactive, QWidget* parent) : QWidget(parent), interactive_(interactive)
{
    auto* content = new QWidget;
    auto* column = new QVBoxLayout(content);
    column->setContentsMargins(4, 4, 4, 4);
    column->setSpacing(6);
    column->addWidget(makeConnectionGroup());
    column->addWidget(makePositionGroup());
    // The rest in tabs, so that the job, its overrides and the console are never below the
    // fold: the DRO stays in view whichever tab is open.
    tabs_ = new QTabWidget;
    tabs_->setObjectName(QStringLiteral("machineTabs"));
    auto* jobTab = new QWidget;
    auto* jobColumn = new QVBoxLayout(jobTab);
    jobColumn->setContentsMargins(2, 4, 2, 2);
    jobColumn->addWidget(makeJobGroup());
    jobColumn->addWidget(makeOverrideGroup());
    jobColumn->addStretch(1);
    tabs_->addTab(jobTab, tr("Job"));
    auto* jogTab = new QWidget;
    auto* jogColumn = new QVBoxLayout(jogTab);
    jogColumn->setContentsMargins(2, 4, 2, 2);
    jogColumn->addWidget(makeJogGroup());
    jogColumn->addStretch(1);
    tabs_->addTab(jogTab, tr("Jog"));
    tabs_->addTab(makeConsoleGroup(), tr("Console"));
    column->addWidget(tabs_, 1);

    auto* scroll = new QScrollArea(this);
    scroll->setWidget(content);
    scroll->setWidgetResizable(true);
    scroll->setFrameShape(QFrame::NoFrame);
    scroll->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
    auto* outer = new QVBoxLayout(this);
    outer->setContentsMargins(0, 0, 0, 0);
    outer->addWidget(scroll);

    connect(&worker_, &MachineWorker::connected, this, &MachinePanel::onConnected);
    connect(&worker_, &MachineWorker::connectFailed, this, &MachinePanel::onConnectFailed);
    connect(&worker_, &MachineWorker::disconnected, this, &MachinePanel::onDisconnected);
    connect(&worker_, &MachineWorker::statusChanged, this, &MachinePanel::onStatus);
    connect(&worker_, &MachineWorker::jobProgress, this, &MachinePanel::onProgress);
    connect(&worker_, &MachineWorker::errorPrompt, this, &MachinePanel::onErrorPrompt);
    connect(&worker_, &MachineWorker::controllerHeld, this, &MachinePanel::onControllerHeld);
    connect(&worker_, &MachineWorker::alarmRaised, this, &MachinePanel::onAlarm);
    connect(&worker_, &MachineWorker::jobEnded, this, &MachinePanel::onJobEnded);
    connect(&worker_, &MachineWorker::checkFinished, this, &MachinePanel::onCheckFinished);
    connect(&worker_, &MachineWorker::consoleLines, this, &MachinePanel::appendConsole);
    connect(&worker_, &MachineWorker::controllerFacts, this,
            [this](const m::ControllerFacts& facts) { facts_ = facts; });
    connect(&worker_, &MachineWorker::jobStarted, this, [this](const QString& name, qulonglong lines, bool checking) {
        jobRunning_ = true;
        progress_ = MachineJobProgress{};
        progress_.total = lines;
        bar_->setRange(0, static_cast<int>(std::min<qulonglong>(lines, 1u << 30)));
        bar_->setValue(0);
        QString what = checking ? tr("Checking %1 ($C, nothing moves)…").arg(name) : tr("Streaming %1…").arg(name);
        if (job_.size() > 1 && stepIndex_ < steps_.size())
            what += tr(" (program %1 of %2)").arg(steps_[stepIndex_].program + 1).arg(job_.size());
        showMessage(what, false);
        updateButtons();
    });
    connect(&worker_, &MachineWorker::jobFailed, this, [this](const QString& message) {
        jobRunning_ = false;
        steps_.clear();
        showMessage(message, true);
        updateButtons();
        if (interactive_) QMessageBox::warning(this, tr("Cannot start the job"), message);
    });
    connect(&worker_, &MachineWorker::commandFailed, this, [this](const QString& message) { showMessage(message, true); });

    installShortcuts();
    try {
        setProfilesDir(QString::fromStdString((m::resourcesDir() / "machines").string()));
    } catch (const core::Error& e) {
        setProfilesDir(QString());
        appendConsole({QStringLiteral("# ") + QString::fromStdString(e.what())});
    }
    updateButtons();
}
MachinePanel::~MachinePanel() = default;

// --- construction -------------------------------------------------------------------------

QWidget* MachinePanel::makeConnectionGroup()
{
    auto* box = new QGroupBox(tr("Connection"));
    auto* rows = new QVBoxLayout(box);
    linkKind_ = new QComboBox;
    linkKind_->setObjectName(QStringLiteral("linkKind"));
    linkKind_->addItem(tr("Built-in simulator"));
    linkKind_->addItem(tr("Serial port"));
    linkKind_->addItem(tr("TCP"));
    linkKind_->setToolTip(tr("Where the controller is: the simulated grblHAL controller of this app, a serial "
                             "port (USB), or a networked controller"));
    linkPages_ = new QStackedWidget;
    auto* simPage = new QLabel(tr("Simulated grblHAL, axes XYZA, in real time"));
    simPage->setWordWrap(true);
    linkPages_->addWidget(simPage);
    auto* serialPage = new QWidget;
    auto* serialRow = new QHBoxLayout(serialPage);
    serialRow->setContentsMargins(0, 0, 0, 0);
    ports_ = new QComboBox;
    ports_->setEditable(true);
    ports_->setObjectName(QStringLiteral("port"));
    ports_->setToolTip(tr("The serial device (see fresa ports); a pty path such as /dev/pts/5 works too"));
    ports_->setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Fixed);
    auto* refresh = new QToolButton;
    refresh->setText(tr("↻"));
    refresh->setToolTip(tr("List the serial ports again"));
    connect(refresh, &QToolButton::clicked, this, &MachinePanel::refreshPorts);
    baud_ = new QComboBox;
    for (const int b : {9600, 19200, 38400, 57600, 115200, 230400, 250000, 460800, 921600}) baud_->addItem(QString::number(b), b);
    baud_->setCurrentText(QStringLiteral("115200"));
    baud_->setToolTip(tr("Baud rate, bits/s (8N1, no flow control)"));
    serialRow->addWidget(ports_, 1);
    serialRow->addWidget(refresh);
    serialRow->addWidget(baud_);
    linkPages_->addWidget(serialPage);
    tcp_ = new QLineEdit;
    tcp_->setObjectName(QStringLiteral("tcp"));
    tcp_->setPlaceholderText(tr("host:port, e.g. 192.168.1.50:23"));
    tcp_->setToolTip(tr("A grblHAL Telnet/raw socket or an ESP32 bridge; also `fresa controller-sim --tcp PORT`"));
    linkPages_->addWidget(tcp_);
    connect(linkKind_, qOverload<int>(&QComboBox::currentIndexChanged), this, [this](int i) {
        linkPages_->setCurrentIndex(i);
        if (i == 1 && ports_->count() == 0) refreshPorts();
    });

    auto* top = new QHBoxLayout;
    top->addWidget(linkKind_);
    connect_ = new QPushButton(tr("Connect"));
    connect_->setObjectName(QStringLiteral("connect"));
    connect(connect_, &QPushButton::clicked, this, &MachinePanel::onConnectClicked);
    top->addWidget(connect_);
    rows->addLayout(top);
    rows->addWidget(linkPages_);
    linkLabel_ = new QLabel(tr("Not connected"));
    linkLabel_->setWordWrap(true);
    rows->addWidget(linkLabel_);
    auto* lostRow = new QHBoxLayout;
    lostLabel_ = new QLabel;
    lostLabel_->setWordWrap(true);
    lostLabel_->setStyleSheet(QStringLiteral("color:#b71c1c;"));
    reconnect_ = new QPushButton(tr("Reconnect"));
    reconnect_->setObjectName(QStringLiteral("reconnect"));
    reconnect_->setToolTip(tr("Connect again to the same controller"));
    connect(reconnect_, &QPushButton::clicked, this, [this] { reconnect(); });
    lostRow->addWidget(lostLabel_, 1);
    lostRow->addWidget(reconnect_);
    lostLabel_->hide();
    reconnect_->hide();
    rows->addLayout(lostRow);
    return box;
}

QWidget* MachinePanel::makePositionGroup()
{
    auto* box = new QGroupBox(tr("Position"));
    auto* grid = new QGridLayout(box);
    grid->setHorizontalSpacing(10);
    grid->setVerticalSpacing(2);
    state_ = new QLabel(tr("Not connected"));
    state_->setObjectName(QStringLiteral("machineState"));
    state_->setAlignment(Qt::AlignCenter);
    QFont stateFont = state_->font();
    stateFont.setBold(true);
    stateFont.setPointSizeF(stateFont.pointSizeF() * 1.2);
    state_->setFont(stateFont);
    state_->setMargin(3);
    state_->setStyleSheet(stateStyle(m::MachineState::Unknown));
    grid->addWidget(state_, 0, 0, 1, 4);

    auto* workHeader = new QLabel(tr("Work"));
    auto* machineHeader = new QLabel(tr("Machine"));
    workHeader->setAlignment(Qt::AlignRight);
    machineHeader->setAlignment(Qt::AlignRight);
    grid->addWidget(workHeader, 1, 1);
    grid->addWidget(machineHeader, 1, 2);

    QFont fixed = QFontDatabase::systemFont(QFontDatabase::FixedFont);
    QFont big = fixed;
    big.setPointSizeF(fixed.pointSizeF() * 1.6);
    big.setBold(true);
    QFont axisFont = font();
    axisFont.setBold(true);
    axisFont.setPointSizeF(axisFont.pointSizeF() * 1.5);
    for (int a = 0; a < 4; ++a) {
        auto* name = new QLabel(QString::fromLatin1(kAxisNames[a]));
        name->setFont(axisFont);
        work_[static_cast<std::size_t>(a)] = new QLabel(QStringLiteral("—"));
        work_[static_cast<std::size_t>(a)]->setFont(big);
        work_[static_cast<std::size_t>(a)]->setAlignment(Qt::AlignRight | Qt::AlignVCenter);
        work_[static_cast<std::size_t>(a)]->setObjectName(QStringLiteral("work%1").arg(QLatin1String(kAxisNames[a])));
        work_[static_cast<std::size_t>(a)]->setMinimumWidth(120);
        machinePos_[static_cast<std::size_t>(a)] = new QLabel(QStringLiteral("—"));
        machinePos_[static_cast<std::size_t>(a)]->setFont(fixed);
        machinePos_[static_cast<std::size_t>(a)]->setAlignment(Qt::AlignRight | Qt::AlignVCenter);
        auto* zero = new QToolButton;
        zero->setText(tr("%1=0").arg(QLatin1String(kAxisNames[a])));
        zero->setToolTip(tr("Make the current %1 position the work zero (G10 L20 P0 %1 0)").arg(QLatin1String(kAxisNames[a])));
        connect(zero, &QToolButton::clicked, this, [this, a] { worker_.zeroAxis(a); });
        zero_[static_cast<std::size_t>(a)] = zero;
        grid->addWidget(name, a + 2, 0);
        grid->addWidget(work_[static_cast<std::size_t>(a)], a + 2, 1);
        grid->addWidget(machinePos_[static_cast<std::size_t>(a)], a + 2, 2);
        grid->addWidget(zero, a + 2, 3);
    }
    grid->setColumnStretch(1, 2);
    grid->setColumnStretch(2, 1);
    feedSpeed_ = new QLabel;
    feedSpeed_->setWordWrap(true);
    grid->addWidget(feedSpeed_, 6, 0, 1, 4);
    return box;
}

QWidget* MachinePanel::makeJogGroup()
{
    jogBox_ = new QGroupBox(tr("Jog"));
    auto* rows = new QVBoxLayout(jogBox_);
    auto* pad = new QGridLayout;
    pad->setSpacing(3);
    struct Key {
        int axis, sign, row, col;
        const char* shortcut;
    };
    const Key keys[] = {{1, +1, 0, 1, "Up"},        {0, -1, 1, 0, "Left"},       {0, +1, 1, 2, "Right"},
                        {1, -1, 2, 1, "Down"},      {2, +1, 0, 4, "Page Up"},    {2, -1, 2, 4, "Page Down"},
                        {3, +1, 0, 6, "Ctrl+Right"}, {3, -1, 2, 6, "Ctrl+Left"}};
    for (const Key& k : keys) {
        auto* b = new QToolButton;
        const QString name = QStringLiteral("%1%2").arg(QLatin1String(kAxisNames[k.axis]), k.sign > 0 ? QStringLiteral("+") : QStringLiteral("−"));
        b->setText(name);
        b->setObjectName(QStringLiteral("jog%1%2").arg(QLatin1String(kAxisNames[k.axis]), k.sign > 0 ? QStringLiteral("plus") : QStringLiteral("minus")));
        b->setMinimumSize(44, 30);
        b->setToolTip(tr("Jog %1 (%2)").arg(name, QLatin1String(k.shortcut)));
        const int axis = k.axis, sign = k.sign;
        connect(b, &QToolButton::clicked, this, [this, axis, sign] {
            if (!continuous_->isChecked()) jogStep(axis, sign);
        });
        connect(b, &QToolButton::pressed, this, [this, axis, sign] {
            if (continuous_->isChecked()) jogPress(axis, sign);
        });
        connect(b, &QToolButton::released, this, [this] {
            if (continuousJogging_) jogRelease();
        });
        pad->addWidget(b, k.row, k.col);
        jogButtons_.push_back(b);
    }
    pad->setColumnMinimumWidth(3, 12);
    pad->setColumnMinimumWidth(5, 4);
    pad->setColumnStretch(7, 1);
    rows->addLayout(pad);

    auto* settings = new QHBoxLayout;
    step_ = new QComboBox;
    step_->setObjectName(QStringLiteral("jogStep"));
    for (const double s : {0.01, 0.1, 1.0, 10.0, 100.0}) step_->addItem(tr("%1 mm | °").arg(s), s);
    step_->setCurrentIndex(2);
    step_->setToolTip(tr("Distance per jog: mm for X Y Z, degrees for A"));
    jogFeed_ = new QDoubleSpinBox;
    jogFeed_->setObjectName(QStringLiteral("jogFeed"));
    jogFeed_->setRange(1, 20000);
    jogFeed_->setDecimals(0);
    jogFeed_->setValue(1000);
    jogFeed_->setSuffix(tr(" mm/min"));
    jogFeed_->setToolTip(tr("Jog feed, mm/min (deg/min for A)"));
    continuous_ = new QCheckBox(tr("Hold"));
    continuous_->setToolTip(tr("Continuous jog: move while the button is held, stop (jog cancel) on release"));
    settings->addWidget(new QLabel(tr("Step")));
    settings->addWidget(step_);
    settings->addWidget(jogFeed_);
    settings->addWidget(continuous_);
    rows->addLayout(settings);

    auto* actions = new QHBoxLayout;
    home_ = new QPushButton(tr("Home"));
    home_->setToolTip(tr("Run the homing cycle ($H)"));
    connect(home_, &QPushButton::clicked, this, [this] { worker_.home(); });
    unlock_ = new QPushButton(tr("Unlock"));
    unlock_->setToolTip(tr("Clear the alarm lock ($X); check the machine first"));
    connect(unlock_, &QPushButton::clicked, this, [this] { worker_.unlock(); });
    zeroAll_ = new QPushButton(tr("Zero all"));
    zeroAll_->setToolTip(tr("Make the current position the work zero of X Y Z A (G10 L20 P0)"));
    connect(zeroAll_, &QPushButton::clicked, this, [this] { worker_.zeroAll(); });
    actions->addWidget(home_);
    actions->addWidget(unlock_);
    actions->addWidget(zeroAll_);
    rows->addLayout(actions);
    return jogBox_;
}

QWidget* MachinePanel::makeJobGroup()
{
    auto* box = new QGroupBox(tr("Programs"));
    auto* rows = new QVBoxLayout(box);
    rows->setSpacing(4);
    auto* machineRow = new QHBoxLayout;
    profiles_ = new QComboBox;
    profiles_->setObjectName(QStringLiteral("machineProfile"));
    profiles_->setToolTip(tr("The machine profile (resources/machines) the programs are checked against before a "
                             "line is sent: travel, A limits, feeds; and the time estimate"));
    profiles_->setSizePolicy(QSizePolicy::Expanding, QSizePolicy::Fixed);
    connect(profiles_, qOverload<int>(&QComboBox::activated), this,
            [this](int i) { setMachineProfile(profiles_->itemText(i)); });
    machineRow->addWidget(new QLabel(tr("Machine")));
    machineRow->addWidget(profiles_, 1);
    rows->addLayout(machineRow);

    auto* fileRow = new QHBoxLayout;
    open_ = new QPushButton(tr("Open G-code…"));
    open_->setToolTip(tr("One or more G-code files: several are streamed in the order chosen"));
    connect(open_, &QPushButton::clicked, this, [this] {
        QSettings settings;
        const QString start = jobFolder_.isEmpty() ? settings.value(QStringLiteral("machine/lastDirectory")).toString() : jobFolder_;
        const QStringList paths = QFileDialog::getOpenFileNames(
            this, tr("Open G-code"), start, tr("G-code (*.nc *.ngc *.gcode *.tap *.cnc *.NC);;All files (*)"));
        if (paths.isEmpty()) return;
        settings.setValue(QStringLiteral("machine/lastDirectory"), QFileInfo(paths.front()).absolutePath());
        const QString error = openPrograms(paths);
        if (!error.isEmpty() && interactive_) QMessageBox::warning(this, tr("Cannot load the G-code"), error);
    });
    programs_ = new QComboBox;
    programs_->setObjectName(QStringLiteral("programs"));
    programs_->setToolTip(tr("The programs of the exported job folder: all of them in order, or one"));
    programs_->setEnabled(false);
    programs_->addItem(tr("(no job folder)"));
    programs_->setSizePolicy(QSizePolicy::Ignored, QSizePolicy::Fixed);
    connect(programs_, qOverload<int>(&QComboBox::activated), this, [this](int i) {
        const QString file = programs_->itemData(i).toString();
        if (file.isEmpty()) return;
        if (i == 0) {
            QStringList all;
            for (int k = 1; k < programs_->count(); ++k) all << programs_->itemData(k).toString();
            openPrograms(all);
        } else {
            openProgram(file);
        }
    });
    fileRow->addWidget(open_);
    fileRow->addWidget(programs_, 1);
    rows->addLayout(fileRow);
    programLabel_ = new QLabel(tr("No program"));
    programLabel_->setObjectName(QStringLiteral("programLabel"));
    programLabel_->setWordWrap(true);
    rows->addWidget(programLabel_);

    auto* buttons = new QHBoxLayout;
    buttons->setSpacing(3);
    check_ = new QPushButton(tr("Check"));
    check_->setToolTip(tr("Run the whole job through the controller's check mode ($C): nothing moves, every "
                          "rejected line is reported"));
    start_ = new QPushButton(tr("Start"));
    start_->setObjectName(QStringLiteral("startJob"));
    start_->setToolTip(tr("Check the programs against the machine, then stream them in order (from the line "
                          "below when it is not 0)"));
    pause_ = new QPushButton(tr("Pause"));
    pause_->setToolTip(tr("Feed hold (!)"));
    resume_ = new QPushButton(tr("Resume"));
    resume_->setToolTip(tr("Cycle start (~): after Pause, or after a program pause (M0)"));
    stop_ = new QPushButton(tr("Stop"));
    stop_->setToolTip(tr("Feed hold, then a soft reset once the machine stopped (the position is kept)"));
    for (QPushButton* b : {check_, start_, pause_, resume_, stop_}) {
        b->setMinimumWidth(30);
        buttons->addWidget(b);
    }
    connect(check_, &QPushButton::clicked, this, &MachinePanel::checkJob);
    connect(start_, &QPushButton::clicked, this, &MachinePanel::startJob);
    connect(pause_, &QPushButton::clicked, this, &MachinePanel::pauseJob);
    connect(resume_, &QPushButton::clicked, this, &MachinePanel::resumeJob);
    connect(stop_, &QPushButton::clicked, this, &MachinePanel::stopJob);
    rows->addLayout(buttons);

    auto* options = new QHBoxLayout;
    checkFirst_ = new QCheckBox(tr("Check first ($C)"));
    checkFirst_->setObjectName(QStringLiteral("checkFirst"));
    checkFirst_->setToolTip(tr("Run the programs through the controller's check mode before cutting; cut only when "
                               "no line was rejected"));
    fromLine_ = new QSpinBox;
    fromLine_->setObjectName(QStringLiteral("fromLine"));
    fromLine_->setRange(0, 100000000);
    fromLine_->setSpecialValueText(tr("start"));
    fromLine_->setToolTip(tr("Resume at this source line of the program named below, with the units, modes, feed, "
                             "spindle and position rebuilt first (0 = the whole job from the start)"));
    connect(fromLine_, qOverload<int>(&QSpinBox::valueChanged), this, [this](int) { updateResumeLabel(); });
    options->addWidget(checkFirst_);
    options->addStretch(1);
    options->addWidget(new QLabel(tr("From line")));
    options->addWidget(fromLine_);
    rows->addLayout(options);
    resumeLabel_ = new QLabel;
    resumeLabel_->setObjectName(QStringLiteral("resumeLabel"));
    resumeLabel_->setWordWrap(true);
    resumeLabel_->setStyleSheet(QStringLiteral("color:#8a4b00;"));
    resumeLabel_->hide();
    rows->addWidget(resumeLabel_);

    auto* barRow = new QHBoxLayout;
    bar_ = new QProgressBar;
    bar_->setRange(0, 1);
    bar_->setValue(0);
    bar_->setFormat(QStringLiteral("%p %"));
    etaLabel_ = new QLabel(tr("ETA —"));
    etaLabel_->setObjectName(QStringLiteral("eta"));
    etaLabel_->setToolTip(tr("Remaining time from the time estimate at the machine profile's feeds and accelerations "
                             "(100 % overrides, holds not counted)"));
    QFont etaFont = etaLabel_->font();
    etaFont.setBold(true);
    etaLabel_->setFont(etaFont);
    barRow->addWidget(bar_, 1);
    barRow->addWidget(etaLabel_);
    rows->addLayout(barRow);
    lineLabel_ = new QLabel;
    lineLabel_->setWordWrap(true);
    rows->addWidget(lineLabel_);
    message_ = new QLabel;
    message_->setWordWrap(true);
    message_->setTextInteractionFlags(Qt::TextSelectableByMouse);
    rows->addWidget(message_);
    return box;
}
QWidget* MachinePanel::makeOverrideGroup()
{
    auto* box = new QGroupBox(tr("Overrides"));
    auto* grid = new QGridLayout(box);
    grid->setVerticalSpacing(2);
    ovTimer_ = new QTimer(this);
    ovTimer_->setSingleShot(true);
    ovTimer_->setInterval(120); // one override sequence per slider pause, not per pixel
    auto slider = [&](const QString& name, int row, QSlider*& s, QLabel*& label) {
        s = new QSlider(Qt::Horizontal);
        s->setRange(10, 200);
        s->setValue(100);
        s->setPageStep(10);
        s->setTickInterval(10);
        s->setToolTip(tr("%1 override, 10..200 % (GRBL steps of 10 and 1 %); double-click the label to reset").arg(name));
        label = new QLabel(QStringLiteral("100 %"));
        label->setMinimumWidth(48);
        auto* reset = new QToolButton;
        reset->setText(QStringLiteral("100"));
        reset->setToolTip(tr("Back to 100 %"));
        connect(reset, &QToolButton::clicked, s, [s] { s->setValue(100); });
        connect(s, &QSlider::valueChanged, this, [this, label](int v) {
            label->setText(QStringLiteral("%1 %").arg(v));
            ovTimer_->start();
        });
        grid->addWidget(new QLabel(name), row, 0);
        grid->addWidget(s, row, 1);
        grid->addWidget(label, row, 2);
        grid->addWidget(reset, row, 3);
    };
    slider(tr("Feed"), 0, feedOv_, feedOvLabel_);
    slider(tr("Spindle"), 1, spindleOv_, spindleOvLabel_);
    feedOv_->setObjectName(QStringLiteral("feedOverride"));
    spindleOv_->setObjectName(QStringLiteral("spindleOverride"));
    connect(ovTimer_, &QTimer::timeout, this, [this] {
        if (!worker_.isConnected()) return;
        const auto& ov = snapshot_.status.overrides;
        if (!ov || (*ov)[0] != feedOv_->value()) worker_.setOverride(Override::Feed, feedOv_->value());
        if (!ov || (*ov)[2] != spindleOv_->value()) worker_.setOverride(Override::Spindle, spindleOv_->value());
    });
    auto* rapidRow = new QHBoxLayout;
    rapidOv_ = new QButtonGroup(this);
    for (const int r : {25, 50, 100}) {
        auto* b = new QToolButton;
        b->setText(QStringLiteral("%1 %").arg(r));
        b->setCheckable(true);
        b->setChecked(r == 100);
        b->setToolTip(tr("Rapid override %1 % (GRBL knows 100, 50 and 25 %)").arg(r));
        rapidOv_->addButton(b, r);
        rapidRow->addWidget(b);
    }
    rapidRow->addStretch(1);
    connect(rapidOv_, &QButtonGroup::idClicked, this,
            [this](int percent) { worker_.setOverride(Override::Rapid, percent); });
    grid->addWidget(new QLabel(tr("Rapid")), 2, 0);
    grid->addLayout(rapidRow, 2, 1, 1, 3);
    return box;
}

QWidget* MachinePanel::makeConsoleGroup()
{
    auto* box = new QWidget;
    auto* rows = new QVBoxLayout(box);
    rows->setContentsMargins(2, 4, 2, 2);
    console_ = new QPlainTextEdit;
    console_->setObjectName(QStringLiteral("console"));
    console_->setReadOnly(true);
    console_->setMaximumBlockCount(kConsoleMaxLines);
    console_->setFont(QFontDatabase::systemFont(QFontDatabase::FixedFont));
    console_->setMinimumHeight(110);
    console_->setLineWrapMode(QPlainTextEdit::NoWrap);
    rows->addWidget(console_, 1);
    auto* row = new QHBoxLayout;
    commandLine_ = new QLineEdit;
    commandLine_->setPlaceholderText(tr("Command ($$, $#, G0 X0 …), Enter sends"));
    connect(commandLine_, &QLineEdit::returnPressed, this, [this] {
        const QString text = commandLine_->text().trimmed();
        if (text.isEmpty()) return;
        worker_.sendCommand(text);
        commandLine_->clear();
    });
    auto* status = new QCheckBox(tr("Status"));
    status->setToolTip(tr("Show the ? queries and status reports (5 per second)"));
    connect(status, &QCheckBox::toggled, this, [this](bool on) { worker_.setConsoleShowsStatus(on); });
    row->addWidget(commandLine_, 1);
    row->addWidget(status);
    rows->addLayout(row);
    return box;
}

void MachinePanel::installShortcuts()
{
    struct Key {
        QKeySequence key;
        int axis, sign;
    };
    const Key keys[] = {{QKeySequence(Qt::Key_Left), 0, -1},        {QKeySequence(Qt::Key_Right), 0, +1},
                        {QKeySequence(Qt::Key_Up), 1, +1},          {QKeySequence(Qt::Key_Down), 1, -1},
                        {QKeySequence(Qt::Key_PageUp), 2, +1},      {QKeySequence(Qt::Key_PageDown), 2, -1},
                        {QKeySequence(QStringLiteral("Ctrl+Right")), 3, +1},
                        {QKeySequence(QStringLiteral("Ctrl+Left")), 3, -1}};
    for (const Key& k : keys) {
        auto* s = new QShortcut(k.key, this);
        s->setContext(Qt::WidgetWithChildrenShortcut);
        const int axis = k.axis, sign = k.sign;
        connect(s, &QShortcut::activated, this, [this, axis, sign] {
            if (jogBox_->isEnabled()) jogStep(axis, sign);
        });
    }
    auto* cancel = new QShortcut(QKeySequence(Qt::Key_Escape), this);
    cancel->setContext(Qt::WidgetWithChildrenShortcut);
    connect(cancel, &QShortcut::activated, this, [this] { worker_.jogCancel(); });
}

// --- connection ---------------------------------------------------------------------------

void MachinePanel::refreshPorts()
{
    const QString current = ports_->currentText();
    ports_->clear();
    try {
        for (const m::SerialPortInfo& p : m::listSerialPorts()) {
            const QString name = QString::fromStdString(p.name);
            const QString description = QString::fromStdString(p.description.empty() ? p.product : p.description);
            ports_->addItem(description.isEmpty() ? name : QStringLiteral("%1 — %2").arg(name, description), name);
        }
    } catch (const core::Error& e) {
        showMessage(tr("Cannot list the serial ports: %1").arg(QString::fromStdString(e.what())), true);
    }
    if (!current.isEmpty()) ports_->setCurrentText(current);
}

void MachinePanel::onConnectClicked()
{
    if (worker_.isConnected() || connecting_) {
        disconnectLink();
        return;
    }
    MachineLink link;
    switch (linkKind_->currentIndex()) {
    case 1: {
        link.kind = MachineLink::Kind::Port;
        const int i = ports_->findText(ports_->currentText());
        link.port = (i >= 0 && !ports_->itemData(i).toString().isEmpty() ? ports_->itemData(i).toString()
                                                                        : ports_->currentText().trimmed())
                        .toStdString();
        link.baud = baud_->currentText().toInt();
        if (link.port.empty()) {
            showMessage(tr("Choose a serial port first."), true);
            return;
        }
        break;
    }
    case 2: {
        link.kind = MachineLink::Kind::Tcp;
        const QString text = tcp_->text().trimmed();
        const int colon = text.lastIndexOf(QLatin1Char(':'));
        bool ok = false;
        const int port = colon > 0 ? text.mid(colon + 1).toInt(&ok) : 0;
        if (!ok || port < 1 || port > 65535) {
            showMessage(tr("TCP: expected host:port with a port 1..65535, got '%1'").arg(text), true);
            return;
        }
        link.host = text.left(colon).toStdString();
        link.tcpPort = port;
        break;
    }
    default: link.kind = MachineLink::Kind::Simulator; link.simulator = builtInSimulator();
    }
    connectTo(link);
}

void MachinePanel::connectTo(const MachineLink& link)
{
    lastLink_ = link;
    lost_ = false;
    connecting_ = true;
    lostLabel_->hide();
    reconnect_->hide();
    linkKind_->setCurrentIndex(link.kind == MachineLink::Kind::Port ? 1 : link.kind == MachineLink::Kind::Tcp ? 2 : 0);
    if (link.kind == MachineLink::Kind::Tcp)
        tcp_->setText(QStringLiteral("%1:%2").arg(QString::fromStdString(link.host)).arg(link.tcpPort));
    if (link.kind == MachineLink::Kind::Port) ports_->setCurrentText(QString::fromStdString(link.port));
    linkLabel_->setText(tr("Connecting to %1…").arg(QString::fromStdString(link.describe())));
    worker_.connectTo(link);
    updateButtons();
}

void MachinePanel::connectSimulator()
{
    MachineLink link;
    link.kind = MachineLink::Kind::Simulator;
    link.simulator = builtInSimulator();
    connectTo(link);
}

void MachinePanel::disconnectLink()
{
    lost_ = false;
    lostLabel_->hide();
    reconnect_->hide();
    worker_.disconnectLink();
}

bool MachinePanel::reconnect()
{
    if (!lastLink_) return false;
    connectTo(*lastLink_);
    return true;
}

bool MachinePanel::reconnectOffered() const { return lost_ && !reconnect_->isHidden(); }

void MachinePanel::onConnected(const QString& description, const QString& controller)
{
    connecting_ = false;
    lost_ = false;
    linkLabel_->setText(tr("Connected to %1: %2").arg(description, controller));
    state_->setText(tr("Connected"));
    updateButtons();
    Q_EMIT linkChanged(true);
}

void MachinePanel::onConnectFailed(const QString& message)
{
    connecting_ = false;
    linkLabel_->setText(tr("Not connected"));
    showMessage(message, true);
    updateButtons();
    if (interactive_) QMessageBox::warning(this, tr("Cannot connect"), message);
    Q_EMIT linkChanged(false);
}

void MachinePanel::onDisconnected(const QString& message, qint64 lastAck, const QString& job, bool byUser)
{
    connecting_ = false;
    const bool wasRunning = jobRunning_;
    jobRunning_ = false;
    facts_ = m::ControllerFacts{};
    snapshot_ = MachineSnapshot{};
    state_->setText(tr("Not connected"));
    state_->setStyleSheet(stateStyle(m::MachineState::Unknown));
    linkLabel_->setText(tr("Not connected"));
    if (!byUser) {
        lost_ = true;
        QString text = tr("Link lost: %1").arg(message);
        if (wasRunning || !job.isEmpty())
            text += tr("\nLast acknowledged line of %1: %2.").arg(job.isEmpty() ? tr("the job") : job).arg(lastAck);
        if (wasRunning || prompt_ != Prompt::None) suggestResume(lastAck);
        lostLabel_->setText(text);
        lostLabel_->show();
        reconnect_->setVisible(lastLink_.has_value());
        steps_.clear();
        prompt_ = Prompt::None;
        pendingPrompt_.clear();
        if (interactive_) {
            QMessageBox box(QMessageBox::Warning, tr("Connection lost"), text, QMessageBox::NoButton, this);
            QPushButton* again = box.addButton(tr("Reconnect"), QMessageBox::AcceptRole);
            box.addButton(QMessageBox::Close);
            box.exec();
            if (box.clickedButton() == again) reconnect();
        }
    }
    updateButtons();
    Q_EMIT linkChanged(false);
}

// --- status -------------------------------------------------------------------------------

void MachinePanel::onStatus(const MachineSnapshot& snapshot)
{
    snapshot_ = snapshot;
    const m::MachineStatus& s = snapshot.status;
    const std::string_view name = m::machineStateName(s.state);
    QString state = s.stateText.empty() ? QString::fromLatin1(name.data(), static_cast<int>(name.size()))
                                        : QString::fromStdString(s.stateText);
    if (s.state == m::MachineState::Unknown) state = tr("Connected");
    if (snapshot.checking) state += tr("  ·  check run");
    state_->setText(state);
    state_->setStyleSheet(stateStyle(s.state));
    // The controller reports its axes in its own order; find X Y Z A by letter.
    const std::string& letters = snapshot.axisLetters.empty() ? std::string("XYZA") : snapshot.axisLetters;
    for (int a = 0; a < 4; ++a) {
        const std::size_t k = letters.find(kAxisNames[a][0]);
        const int i = k == std::string::npos ? -1 : static_cast<int>(k);
        auto text = [&](const std::optional<m::AxisVector>& v) {
            return (v && i >= 0 && i < v->count) ? formatAxis((*v)[i], a) : QStringLiteral("—");
        };
        work_[static_cast<std::size_t>(a)]->setText(text(s.wpos));
        machinePos_[static_cast<std::size_t>(a)]->setText(text(s.mpos));
    }
    QStringList info;
    if (s.feed) info << tr("Feed %1 mm/min").arg(*s.feed, 0, 'f', 0);
    if (s.spindle) info << tr("Spindle %1 rpm").arg(*s.spindle, 0, 'f', 0);
    if (s.overrides) info << tr("Ov %1/%2/%3 %").arg((*s.overrides)[0]).arg((*s.overrides)[1]).arg((*s.overrides)[2]);
    if (s.plannerBlocksFree && s.rxBytesFree) info << tr("Buffer: %1 blocks, %2 bytes free").arg(*s.plannerBlocksFree).arg(*s.rxBytesFree);
    if (!s.pins.empty()) info << tr("Pins %1").arg(QString::fromStdString(s.pins));
    feedSpeed_->setText(info.join(QStringLiteral("  ·  ")));
    if (s.overrides) {
        // Show the controller's values where the user is not dragging.
        if (!feedOv_->isSliderDown() && !ovTimer_->isActive()) {
            const QSignalBlocker block(feedOv_);
            feedOv_->setValue((*s.overrides)[0]);
            feedOvLabel_->setText(QStringLiteral("%1 %").arg((*s.overrides)[0]));
        }
        if (!spindleOv_->isSliderDown() && !ovTimer_->isActive()) {
            const QSignalBlocker block(spindleOv_);
            spindleOv_->setValue((*s.overrides)[2]);
            spindleOvLabel_->setText(QStringLiteral("%1 %").arg((*s.overrides)[2]));
        }
        if (QAbstractButton* b = rapidOv_->button((*s.overrides)[1])) b->setChecked(true);
    }
    updateButtons();
    if (s.wpos) {
        auto at = [&](char letter) {
            const std::size_t k = letters.find(letter);
            return k != std::string::npos && static_cast<int>(k) < s.wpos->count ? (*s.wpos)[static_cast<int>(k)] : 0.0;
        };
        Q_EMIT toolPosition(at('X'), at('Y'), at('Z'), at('A'));
    }
    Q_EMIT statusShown();
}

QString MachinePanel::axisText(int axis, bool work) const
{
    if (axis < 0 || axis > 3) return {};
    return (work ? work_ : machinePos_)[static_cast<std::size_t>(axis)]->text();
}

QString MachinePanel::stateText() const { return state_->text(); }

QString MachinePanel::consoleText() const { return console_->toPlainText(); }

void MachinePanel::appendConsole(const QStringList& lines)
{
    QScrollBar* bar = console_->verticalScrollBar();
    const bool atEnd = bar->value() >= bar->maximum() - 2;
    console_->appendPlainText(lines.join(QLatin1Char('\n')));
    if (atEnd) bar->setValue(bar->maximum());
}

void MachinePanel::showMessage(const QString& text, bool error)
{
    message_->setText(text);
    message_->setStyleSheet(error ? QStringLiteral("color:#b71c1c;") : QString());
    if (error) appendConsole({QStringLiteral("# ") + text});
}

// --- jog ----------------------------------------------------------------------------------

double MachinePanel::jogStepSize() const { return step_->currentData().toDouble(); }

void MachinePanel::jogStep(int axis, int sign) { worker_.jog(axis, sign * jogStepSize(), jogFeed_->value()); }

void MachinePanel::jogPress(int axis, int sign)
{
    continuousJogging_ = true;
    worker_.jogContinuous(axis, sign, jogFeed_->value());
}

void MachinePanel::jogRelease()
{
    continuousJogging_ = false;
    worker_.jogCancel();
}

// --- job ----------------------------------------------------------------------------------

namespace {


/// "1 h 02 min", "3 min 05 s", "45 s"; "—" when unknown (< 0).
QString formatEta(double seconds)
{
    if (seconds < 0) return QStringLiteral("—");
    const long s = std::lround(seconds);
    if (s >= 3600) return QObject::tr("%1 h %2 min").arg(s / 3600).arg(s / 60 % 60, 2, 10, QLatin1Char('0'));
    if (s >= 60) return QObject::tr("%1 min %2 s").arg(s / 60).arg(s % 60, 2, 10, QLatin1Char('0'));
    return QObject::tr("%1 s").arg(s);
}

std::string readAll(const QString& path)
{
    QFile file(path);
    if (!file.open(QIODevice::ReadOnly))
        throw core::InputError(path.toStdString(), "cannot open the G-code file: " + file.errorString().toStdString());
    const QByteArray bytes = file.readAll();
    return std::string(bytes.constData(), static_cast<std::size_t>(bytes.size()));
}

/// <dir>/<stem>.joblog for a program file.
std::string jobLogPath(const QString& programPath)
{
    const QFileInfo info(programPath);
    return QDir(info.absolutePath()).filePath(info.completeBaseName() + QStringLiteral(".joblog")).toStdString();
}

} // namespace

MachinePanel::Program MachinePanel::loadProgram(const QString& name, const QString& path, std::string text)
{
    Program p;
    p.name = name;
    p.path = path;
    p.text = std::move(text);
    const std::string where = (path.isEmpty() ? name : path).toStdString();
    // Programs written for another controller are refused before anything is sent (as
    // `fresa send`).
    m::StreamProgram sp = m::readStreamProgram(p.text, where);
    p.lines = std::move(sp.lines);
    for (const auto& h : sp.header) p.header << QString::fromStdString(h);
    p.moves = gcode::interpret(gcode::parse(p.text, where), {});
    return p;
}

void MachinePanel::estimate(Program& p) const
{
    p.secondsAfterLine.clear();
    if (!profile_ || p.lines.empty()) return;
    // Remaining time per source line, from the motion planner (gcode/time_estimate.hpp):
    // [L] = the moves of the lines after L.
    const gcode::TimeEstimate est = gcode::estimateTime(p.moves.moves, m::motionLimits(*profile_));
    const std::int64_t lastLine = p.lines.back().sourceLine;
    p.secondsAfterLine.assign(static_cast<std::size_t>(lastLine) + 2, 0.0);
    for (std::size_t i = 0; i < p.moves.moves.size() && i < est.moveSeconds.size(); ++i) {
        const auto l = static_cast<std::size_t>(std::clamp<std::int64_t>(p.moves.moves[i].line, 1, lastLine + 1));
        p.secondsAfterLine[l - 1] += est.moveSeconds[i];
    }
    for (std::size_t i = p.secondsAfterLine.size() - 1; i-- > 0;) p.secondsAfterLine[i] += p.secondsAfterLine[i + 1];
}

QString MachinePanel::openProgram(const QString& path) { return openPrograms({path}); }

QString MachinePanel::openPrograms(const QStringList& paths)
{
    std::vector<Program> job;
    try {
        for (const QString& path : paths) job.push_back(loadProgram(QFileInfo(path).fileName(), path, readAll(path)));
    } catch (const core::Error& e) {
        const QString error = QString::fromStdString(e.what());
        showMessage(error, true);
        return error;
    }
    setJob(std::move(job));
    programLabel_->setToolTip(paths.join(QLatin1Char('\n')));
    return {};
}

QString MachinePanel::setProgram(const QString& name, const QString& text)
{
    std::vector<Program> job;
    try {
        job.push_back(loadProgram(name, QString(), text.toStdString()));
    } catch (const core::Error& e) {
        const QString error = QString::fromStdString(e.what());
        showMessage(error, true);
        return error;
    }
    setJob(std::move(job));
    programLabel_->setToolTip(QString());
    return {};
}

void MachinePanel::setJob(std::vector<Program> job)
{
    job_ = std::move(job);
    for (Program& p : job_) estimate(p);
    programName_ = job_.empty() ? QString() : job_.front().name;
    steps_.clear();
    resumeProgram_ = 0;
    fromLine_->setValue(0);
    QString text;
    if (job_.size() == 1) {
        text = tr("%1 — %n line(s) to send", nullptr, static_cast<int>(job_.front().lines.size())).arg(job_.front().name);
    } else if (!job_.empty()) {
        QStringList names;
        for (const Program& p : job_) names << p.name;
        text = tr("%n programs, in order: %1", nullptr, static_cast<int>(job_.size())).arg(names.join(QStringLiteral(", ")));
    } else {
        text = tr("No program");
    }
    const double total = estimatedSeconds();
    if (total >= 0) text += tr(" · about %1 on %2").arg(formatEta(total), machineProfileName());
    programLabel_->setText(text);
    updateResumeLabel();
    showMessage(QString(), false);
    updateButtons();
}

std::size_t MachinePanel::programLines() const
{
    std::size_t n = 0;
    for (const Program& p : job_) n += p.lines.size();
    return n;
}

double MachinePanel::estimatedSeconds() const
{
    if (job_.empty()) return -1.0;
    double total = 0.0;
    for (const Program& p : job_) {
        if (p.secondsAfterLine.empty()) return -1.0;
        total += p.secondsAfterLine.front();
    }
    return total;
}

void MachinePanel::setJobFolder(const QString& dir)
{
    jobFolder_ = dir;
    programs_->clear();
    const QStringList files =
        dir.isEmpty() ? QStringList()
                      : QDir(dir).entryList({QStringLiteral("*.nc"), QStringLiteral("*.ngc"), QStringLiteral("*.gcode"),
                                             QStringLiteral("*.tap"), QStringLiteral("*.cnc")},
                                            QDir::Files, QDir::Name);
    if (files.isEmpty()) {
        programs_->addItem(dir.isEmpty() ? tr("(no job folder)") : tr("(no programs in the job folder)"));
        programs_->setEnabled(false);
        return;
    }
    QStringList paths;
    for (const QString& f : files) paths << QDir(dir).filePath(f);
    programs_->addItem(tr("All %n program(s) of the job, in order", nullptr, static_cast<int>(files.size())), dir);
    for (int i = 0; i < files.size(); ++i) programs_->addItem(files[i], paths[i]);
    programs_->setCurrentIndex(0);
    updateButtons();
    openPrograms(paths);
}

void MachinePanel::setProfilesDir(const QString& machinesDir)
{
    profilesDir_ = machinesDir;
    const QString current = machineProfileName();
    profiles_->clear();
    const std::vector<std::string> names =
        machinesDir.isEmpty() ? std::vector<std::string>{} : m::listProfiles(machinesDir.toStdString());
    for (const std::string& n : names) profiles_->addItem(QString::fromStdString(n));
    if (names.empty()) {
        profiles_->addItem(tr("(no machine profiles)"));
        profiles_->setEnabled(false);
        profile_.reset();
        return;
    }
    profiles_->setEnabled(true);
    if (!current.isEmpty() && setMachineProfile(current)) return;
    if (setMachineProfile(QStringLiteral("generic-grblhal-4axis"))) return;
    setMachineProfile(profiles_->itemText(0));
}

bool MachinePanel::setMachineProfile(const QString& name)
{
    const int i = profiles_->findText(name);
    if (i < 0 || profilesDir_.isEmpty()) return false;
    try {
        profile_ = m::loadProfile(std::filesystem::path(profilesDir_.toStdString()) / (name.toStdString() + ".json"));
    } catch (const core::Error& e) {
        showMessage(QString::fromStdString(e.what()), true);
        return false;
    }
    profiles_->setCurrentIndex(i);
    profiles_->setToolTip(QString::fromStdString(profile_->description));
    if (!job_.empty()) {
        for (Program& p : job_) estimate(p);
        const double total = estimatedSeconds();
        QString text = programLabel_->text();
        const int cut = text.indexOf(QStringLiteral(" · about "));
        if (cut >= 0) text = text.left(cut);
        if (total >= 0) text += tr(" · about %1 on %2").arg(formatEta(total), name);
        programLabel_->setText(text);
    }
    return true;
}

QString MachinePanel::machineProfileName() const
{
    return profile_ ? QString::fromStdString(profile_->name) : QString();
}

m::ControllerFacts MachinePanel::controllerFacts() const
{
    m::ControllerFacts f = facts_;
    f.workOffset = snapshot_.status.wco;
    return f;
}

void MachinePanel::setResumeLine(std::int64_t line)
{
    fromLine_->setValue(static_cast<int>(std::clamp<std::int64_t>(line, 0, fromLine_->maximum())));
}

std::int64_t MachinePanel::resumeLine() const { return fromLine_->value(); }

void MachinePanel::updateResumeLabel()
{
    if (fromLine_->value() == 0 || job_.empty()) {
        resumeLabel_->hide();
        return;
    }
    const int k = std::clamp(resumeProgram_, 0, static_cast<int>(job_.size()) - 1);
    QString text = tr("Start resumes %1 at line %2").arg(job_[static_cast<std::size_t>(k)].name).arg(fromLine_->value());
    if (static_cast<std::size_t>(k) + 1 < job_.size())
        text += tr(", then the next %n program(s)", nullptr, static_cast<int>(job_.size()) - k - 1);
    text += tr(" (0 = the whole job).");
    resumeLabel_->setText(text);
    resumeLabel_->show();
}

void MachinePanel::suggestResume(std::int64_t lastAck)
{
    if (steps_.empty() || stepIndex_ >= steps_.size() || job_.empty()) return;
    const RunStep st = steps_[stepIndex_];
    if (st.check) return;
    const Program& p = job_[st.program];
    // A resumed run acknowledges its preamble as line N - 1: lastAck stays a program line.
    if (lastAck <= 0 && st.program == 0 && fromLine_->value() == 0) return; // nothing done yet: start over
    resumeProgram_ = static_cast<int>(st.program);
    const std::int64_t next = std::max<std::int64_t>(lastAck + 1, 1);
    fromLine_->setValue(static_cast<int>(std::min<std::int64_t>(next, fromLine_->maximum())));
    updateResumeLabel();
    appendConsole({tr("# resume: %1 from line %2 (last acknowledged line %3); \"From line\" is set, Start resumes there")
                       .arg(p.name)
                       .arg(next)
                       .arg(lastAck)});
    resumeLabel_->setText(tr("Last acknowledged line of %1: %2. Start resumes at line %3 (From line, pre-filled); "
                             "check the tool and the work zero first.")
                              .arg(p.name)
                              .arg(lastAck)
                              .arg(next));
}

void MachinePanel::setCheckFirst(bool on) { checkFirst_->setChecked(on); }

void MachinePanel::startJob()
{
    if (prompt_ == Prompt::NextProgram) {
        answerNextProgramPrompt(true);
        return;
    }
    beginRun(false);
}

void MachinePanel::checkJob() { beginRun(true); }

void MachinePanel::beginRun(bool checkOnly)
{
    if (job_.empty() || !worker_.isConnected() || jobRunning_ || snapshot_.busy || !steps_.empty()) return;
    lastCheckFailed_ = false;
    const std::int64_t from = checkOnly ? 0 : fromLine_->value();
    const std::size_t first = from > 0 ? static_cast<std::size_t>(std::clamp(resumeProgram_, 0, static_cast<int>(job_.size()) - 1)) : 0;

    // Preflight: every program that will run, against the profile and the controller.
    const m::ControllerFacts facts = controllerFacts();
    QStringList refusals, warnings;
    if (!profile_) {
        warnings << tr("# warning: no machine profile: the programs are not checked against the machine");
    } else {
        for (std::size_t k = first; k < job_.size(); ++k) {
            const Program& p = job_[k];
            const std::string name = p.name.toStdString();
            m::PreflightReport report;
            if (checkOnly && !p.moves.errors.empty()) {
                // For a $C check the controller decides what it accepts (as `fresa send --check`).
                gcode::InterpretResult moves = p.moves;
                for (const auto& e : moves.errors)
                    warnings << tr("# note: %1:%2: %3 (the controller's check decides)")
                                    .arg(p.name)
                                    .arg(e.line)
                                    .arg(QString::fromStdString(e.message));
                moves.errors.clear();
                report = m::preflight(moves, *profile_, facts);
            } else {
                report = m::preflight(p.moves, *profile_, facts);
            }
            for (const m::PreflightFinding& f : report.findings)
                if (f.severity == m::PreflightFinding::Severity::Warn)
                    warnings << tr("# warning: %1:%2: %3").arg(p.name).arg(f.line).arg(QString::fromStdString(f.message));
            if (!report.fits()) refusals << QString::fromStdString(report.refusalText(name)).trimmed();
        }
    }
    if (!warnings.isEmpty()) appendConsole(warnings);
    if (!refusals.isEmpty()) {
        const QString text = tr("Not started: the job does not fit %1. Nothing was sent.\n%2")
                                 .arg(machineProfileName(), refusals.join(QLatin1Char('\n')));
        showMessage(text, true);
        Q_EMIT preflightRefused(text);
        if (interactive_) {
            QMessageBox box(QMessageBox::Critical, tr("The job does not fit the machine"),
                            tr("The job does not fit %1; nothing was sent.").arg(machineProfileName()), QMessageBox::Ok,
                            this);
            box.setInformativeText(refusals.join(QLatin1Char('\n')).left(1500));
            box.setDetailedText(refusals.join(QLatin1Char('\n')));
            box.exec();
        }
        return;
    }

    // What each program sends: its lines, or for the resumed one machine::planResume's.
    runLines_.assign(job_.size(), {});
    for (std::size_t k = first; k < job_.size(); ++k) runLines_[k] = job_[k].lines;
    if (from > 0) {
        const Program& p = job_[first];
        m::ResumePlan plan;
        try {
            plan = m::planResume(p.text, p.name.toStdString(), from, m::ResumeParams{});
        } catch (const core::Error& e) {
            const QString text = tr("Cannot resume %1 at line %2: %3").arg(p.name).arg(from).arg(QString::fromStdString(e.what()));
            showMessage(text, true);
            if (interactive_) QMessageBox::warning(this, tr("Cannot resume"), text);
            return;
        }
        runLines_[first] = std::move(plan.lines);
        QStringList notes;
        for (const std::string& n : plan.notes) notes << QString::fromStdString(n);
        QStringList console{tr("# resuming %1 at line %2 (%n preamble line(s) first):", nullptr,
                               static_cast<int>(plan.preambleLines))
                                .arg(p.name)
                                .arg(plan.resumeLine)};
        for (const QString& n : notes) console << QStringLiteral("#   ") + n;
        appendConsole(console);
        Q_EMIT resumePlanned(notes);
        if (interactive_) {
            QMessageBox box(QMessageBox::Question, tr("Resume from line %1").arg(plan.resumeLine),
                            tr("Resume %1 at line %2. Before it, the machine is brought to the state that line "
                               "expects:")
                                .arg(p.name)
                                .arg(plan.resumeLine),
                            QMessageBox::NoButton, this);
            box.setInformativeText(QStringLiteral("• ") + notes.join(QStringLiteral("\n• ")));
            QPushButton* go = box.addButton(tr("Resume"), QMessageBox::AcceptRole);
            box.addButton(QMessageBox::Cancel);
            box.exec();
            if (box.clickedButton() != go) return;
        }
    }

    steps_.clear();
    const bool check = checkOnly || checkFirst_->isChecked();
    if (check)
        for (std::size_t k = first; k < job_.size(); ++k) steps_.push_back({k, true});
    if (!checkOnly)
        for (std::size_t k = first; k < job_.size(); ++k) steps_.push_back({k, false});
    stepIndex_ = 0;
    runStep();
}

void MachinePanel::runStep()
{
    if (stepIndex_ >= steps_.size()) return;
    const RunStep st = steps_[stepIndex_];
    const Program& p = job_[st.program];
    MachineJob j;
    j.name = p.name;
    j.lines = runLines_[st.program];
    if (!st.check) j.secondsAfterLine = p.secondsAfterLine;
    j.logPath = p.path.isEmpty() ? std::string() : jobLogPath(p.path);
    j.checkOnly = st.check;
    programName_ = p.name;
    jobRunning_ = true;
    worker_.startJob(std::move(j));
    updateButtons();
}

double MachinePanel::jobSecondsFrom(std::size_t step) const
{
    double total = 0.0;
    for (std::size_t i = step; i < steps_.size(); ++i) {
        if (steps_[i].check) continue;
        const Program& p = job_[steps_[i].program];
        if (!p.secondsAfterLine.empty()) total += p.secondsAfterLine.front();
    }
    return total;
}

void MachinePanel::pauseJob() { worker_.pause(); }

void MachinePanel::resumeJob()
{
    if (prompt_ == Prompt::Pause) {
        answerPausePrompt(true);
        return;
    }
    worker_.resume();
}

void MachinePanel::stopJob()
{
    if (prompt_ == Prompt::NextProgram) {
        answerNextProgramPrompt(false);
        return;
    }
    prompt_ = Prompt::None;
    pendingPrompt_.clear();
    worker_.stop();
}

void MachinePanel::onProgress(const MachineJobProgress& p)
{
    progress_ = p;
    bar_->setRange(0, static_cast<int>(std::min<std::size_t>(std::max<std::size_t>(p.total, 1), 1u << 30)));
    bar_->setValue(static_cast<int>(std::min<std::size_t>(p.acknowledged, 1u << 30)));
    lineLabel_->setText(tr("%1line %2 · %3 of %4 acknowledged · elapsed %5")
                            .arg(p.checking ? tr("Check: ") : QString())
                            .arg(p.lastAcknowledgedSourceLine)
                            .arg(p.acknowledged)
                            .arg(p.total)
                            .arg(formatEta(p.elapsedSeconds)));
    if (p.checking) {
        etaLabel_->setText(tr("Check run"));
        return;
    }
    const double later = p.etaEstimated && p.etaSeconds >= 0 ? jobSecondsFrom(stepIndex_ + 1) : 0.0;
    etaLabel_->setText(tr("ETA %1").arg(formatEta(p.etaSeconds < 0 ? p.etaSeconds : p.etaSeconds + later)));
    if (later > 0)
        lineLabel_->setText(lineLabel_->text() + tr(" · this program %1, later programs %2")
                                                     .arg(formatEta(p.etaSeconds), formatEta(later)));
}

void MachinePanel::onErrorPrompt(const MachineJobError& error)
{
    prompt_ = Prompt::Error;
    pendingPrompt_ = tr("Line %1 '%2' was rejected: %3\nThe machine is on feed hold. Continue with the next line, or "
                        "stop the job?")
                         .arg(error.sourceLine)
                         .arg(QString::fromStdString(error.text), QString::fromStdString(error.message));
    showMessage(tr("error:%1 at line %2").arg(error.code).arg(error.sourceLine), true);
    updateButtons();
    Q_EMIT errorPrompted(pendingPrompt_);
    if (!interactive_) return;
    QMessageBox box(QMessageBox::Warning, tr("The controller rejected a line"), pendingPrompt_, QMessageBox::NoButton, this);
    QPushButton* go = box.addButton(tr("Continue"), QMessageBox::AcceptRole);
    box.addButton(tr("Stop the job"), QMessageBox::RejectRole);
    box.exec();
    answerErrorPrompt(box.clickedButton() == go);
}

void MachinePanel::answerErrorPrompt(bool continueJob)
{
    if (prompt_ != Prompt::Error) return;
    prompt_ = Prompt::None;
    pendingPrompt_.clear();
    if (continueJob) worker_.continueAfterError();
    else worker_.stop();
    updateButtons();
}

void MachinePanel::onControllerHeld(qint64 line)
{
    if (!jobRunning_ || prompt_ != Prompt::None) return;
    const std::size_t k = stepIndex_ < steps_.size() ? steps_[stepIndex_].program : 0;
    const QString msg = line > 0 && k < job_.size() ? QString::fromStdString(m::pauseMessage(job_[k].text, line)) : QString();
    prompt_ = Prompt::Pause;
    pendingPrompt_ = line > 0 ? tr("Program paused at line %1%2. Change the tool, then Continue.")
                                    .arg(line)
                                    .arg(msg.isEmpty() ? QString() : QStringLiteral(": ") + msg)
                              : tr("The controller holds the job (its hold button or the door?). Continue when it is "
                                   "safe, or stop the job.");
    showMessage(pendingPrompt_, false);
    updateButtons();
    Q_EMIT pausePrompted(pendingPrompt_);
    if (!interactive_) return;
    QMessageBox box(QMessageBox::Information, line > 0 ? tr("Program pause (M0)") : tr("Hold"), pendingPrompt_,
                    QMessageBox::NoButton, this);
    QPushButton* go = box.addButton(tr("Continue"), QMessageBox::AcceptRole);
    box.addButton(tr("Stop the job"), QMessageBox::RejectRole);
    box.exec();
    answerPausePrompt(box.clickedButton() == go);
}

void MachinePanel::answerPausePrompt(bool continueJob)
{
    if (prompt_ != Prompt::Pause) return;
    prompt_ = Prompt::None;
    pendingPrompt_.clear();
    showMessage(continueJob ? tr("Continuing %1…").arg(programName_) : tr("Stopping…"), false);
    if (continueJob) worker_.resume();
    else worker_.stop();
    updateButtons();
}

void MachinePanel::answerNextProgramPrompt(bool start)
{
    if (prompt_ != Prompt::NextProgram) return;
    prompt_ = Prompt::None;
    pendingPrompt_.clear();
    if (start) {
        runStep();
        return;
    }
    const std::size_t next = steps_[stepIndex_].program;
    showMessage(tr("Job ended before %1: %2 of %3 programs sent.").arg(job_[next].name).arg(next).arg(job_.size()), false);
    resumeProgram_ = static_cast<int>(next);
    fromLine_->setValue(1);
    updateResumeLabel();
    steps_.clear();
    updateButtons();
}

void MachinePanel::onAlarm(int code, const QString& text)
{
    lastAlarm_ = code != 0 ? text : tr("The controller is in Alarm state. %1").arg(text);
    showMessage(lastAlarm_, true);
    Q_EMIT alarmShown(lastAlarm_);
    if (interactive_) QMessageBox::critical(this, code != 0 ? tr("ALARM:%1").arg(code) : tr("Alarm"), lastAlarm_);
}

void MachinePanel::onJobEnded(machine::StreamState state, const QString& message)
{
    jobRunning_ = false;
    prompt_ = Prompt::None;
    pendingPrompt_.clear();
    const bool inRun = stepIndex_ < steps_.size();
    const RunStep st = inRun ? steps_[stepIndex_] : RunStep{};
    const bool ok = state == m::StreamState::Finished && !(st.check && lastCheckFailed_);
    switch (state) {
    case m::StreamState::Finished:
        if (!(st.check && lastCheckFailed_))
            showMessage(message.isEmpty() ? tr("%1 done: %2 lines acknowledged.").arg(programName_).arg(progress_.acknowledged)
                                          : message.left(1).toUpper() + message.mid(1) + QLatin1Char('.'),
                        false);
        break;
    case m::StreamState::Stopped: showMessage(tr("Stopped: %1").arg(message), false); break;
    default: showMessage(message, true);
    }
    if (inRun) {
        if (ok && stepIndex_ + 1 < steps_.size()) {
            ++stepIndex_;
            const RunStep next = steps_[stepIndex_];
            if (!next.check && !st.check) {
                // The next program of the job: its mounting and zeroing first.
                const Program& p = job_[next.program];
                QStringList header;
                for (QString h : p.header) {
                    if (h.startsWith(QLatin1Char('(')) && h.endsWith(QLatin1Char(')'))) h = h.mid(1, h.size() - 2);
                    header << h.trimmed();
                }
                prompt_ = Prompt::NextProgram;
                pendingPrompt_ = tr("%1 finished. Next: program %2 of %3, %4.")
                                     .arg(job_[st.program].name)
                                     .arg(next.program + 1)
                                     .arg(job_.size())
                                     .arg(p.name);
                if (!header.isEmpty()) pendingPrompt_ += QStringLiteral("\n\n") + header.join(QLatin1Char('\n'));
                pendingPrompt_ += QStringLiteral("\n\n") + tr("Mount and zero as described (jog and zero here), then "
                                                              "Start %1.").arg(p.name);
                showMessage(pendingPrompt_, false);
                updateButtons();
                Q_EMIT jobEnded(state, message);
                Q_EMIT nextProgramPrompted(pendingPrompt_);
                if (interactive_) {
                    // Not modal: the operator jogs and zeroes in the panel meanwhile.
                    auto* box = new QMessageBox(QMessageBox::Information, tr("Next program: %1").arg(p.name),
                                                pendingPrompt_, QMessageBox::NoButton, this);
                    box->setAttribute(Qt::WA_DeleteOnClose);
                    box->setModal(false);
                    QPushButton* go = box->addButton(tr("Start %1").arg(p.name), QMessageBox::AcceptRole);
                    QPushButton* end = box->addButton(tr("End the job here"), QMessageBox::RejectRole);
                    connect(box, &QMessageBox::buttonClicked, this, [this, go, end](QAbstractButton* b) {
                        if (b == go) answerNextProgramPrompt(true);
                        else if (b == end) answerNextProgramPrompt(false);
                    });
                    box->show();
                }
                return;
            }
            if (!next.check && st.check) appendConsole({tr("# check passed: streaming for real")});
            runStep();
            updateButtons();
            Q_EMIT jobEnded(state, message);
            return;
        }
        if (ok) {
            if (!st.check) {
                const int n = static_cast<int>(std::count_if(steps_.begin(), steps_.end(), [](const RunStep& r) { return !r.check; }));
                if (job_.size() > 1) showMessage(tr("Job done: %n program(s) sent.", nullptr, n), false);
                resumeProgram_ = 0;
                fromLine_->setValue(0);
                updateResumeLabel();
            }
            steps_.clear();
            updateButtons();
            Q_EMIT jobEnded(state, message);
            Q_EMIT jobCompleted();
            return;
        }
        if (!st.check && (state == m::StreamState::Stopped || state == m::StreamState::Alarm || state == m::StreamState::Error))
            suggestResume(progress_.lastAcknowledgedSourceLine);
        steps_.clear();
    }
    updateButtons();
    Q_EMIT jobEnded(state, message);
}

void MachinePanel::onCheckFinished(const QStringList& errors, bool complete)
{
    lastCheckFailed_ = !errors.isEmpty() || !complete;
    if (!errors.isEmpty()) {
        QStringList lines{tr("# check of %1: %n line(s) rejected", nullptr, static_cast<int>(errors.size())).arg(programName_)};
        for (const QString& e : errors) lines << QStringLiteral("#   ") + e;
        appendConsole(lines);
        const QString text = tr("The check of %1 rejected %n line(s); nothing was cut. First: %2", nullptr,
                                static_cast<int>(errors.size()))
                                 .arg(programName_, errors.front());
        showMessage(text, true);
        if (interactive_) {
            QMessageBox box(QMessageBox::Warning, tr("Check failed"), text, QMessageBox::Ok, this);
            box.setDetailedText(errors.join(QLatin1Char('\n')));
            box.exec();
        }
    } else if (complete) {
        showMessage(tr("Check of %1 passed: no line rejected.").arg(programName_), false);
    }
    Q_EMIT checkEnded(errors);
}

void MachinePanel::updateButtons()
{
    const bool connected = worker_.isConnected();
    const m::StreamState s = snapshot_.stream;
    const bool running = jobRunning_ || snapshot_.busy;
    const bool between = prompt_ == Prompt::NextProgram; // between two programs: jog and zero allowed
    const bool hasProgram = !job_.empty();
    connect_->setText(connected || connecting_ ? tr("Disconnect") : tr("Connect"));
    linkKind_->setEnabled(!connected && !connecting_);
    linkPages_->setEnabled(!connected && !connecting_);
    linkPages_->setVisible(!connected && !connecting_); // the link label says where, once connected
    const bool idle = connected && !running;
    jogBox_->setEnabled(idle);
    for (QToolButton* z : zero_) z->setEnabled(idle);
    check_->setEnabled(idle && hasProgram && !between);
    start_->setEnabled(idle && hasProgram);
    start_->setText(between && stepIndex_ < steps_.size() ? tr("Start %1").arg(job_[steps_[stepIndex_].program].name)
                                                          : tr("Start"));
    pause_->setEnabled(connected && s == m::StreamState::Running && prompt_ != Prompt::Pause);
    resume_->setEnabled(connected && (s == m::StreamState::Paused || prompt_ == Prompt::Pause));
    stop_->setEnabled(connected && (s == m::StreamState::Running || s == m::StreamState::Paused || between ||
                                    (s == m::StreamState::Error && running)));
    checkFirst_->setEnabled(!running && !between);
    fromLine_->setEnabled(!running && !between);
    open_->setEnabled(!running && !between);
    profiles_->setEnabled(!running && !between && profiles_->count() > 0 && profile_.has_value());
    programs_->setEnabled(!running && !between && programs_->count() > 1);
    commandLine_->setEnabled(idle);
}

} // namespace fresa::app
