// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/simulate_panel.hpp"

#include "gui/job_worker.hpp"
#include "gui/model_view.hpp"
#include "gui/text_format.hpp"

#include "fresa/core/error.hpp"

#include <QButtonGroup>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFontDatabase>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QRadioButton>
#include <QScrollArea>
#include <QSlider>
#include <QSplitter>
#include <QTextBlock>
#include <QTimer>
#include <QToolButton>
#include <QTreeWidget>
#include <QVBoxLayout>

#include <algorithm>
#include <cmath>
#include <map>

namespace fresa::app {
namespace {

/// The GUI's default resolution: 0.2 mm verifies a 60 x 100 mm stock in seconds, not the
/// minute of the CLI's 0.05 mm (which `fresa verify` keeps for the real check).
constexpr const char* kGuiResolution = "0.2";

const core::ParamInfo& playbackCellInfo()
{
    static const core::ParamInfo info{"playback-cell",
                                      core::ParamInfo::Type::Real,
                                      "mm",
                                      0.1,
                                      5.0,
                                      "ray spacing of the playback stock: coarse, as it is cut and re-meshed live "
                                      "(the verification's own stock uses --resolution)",
                                      "0.5",
                                      {}};
    return info;
}

/// Verify parameters by group; the picture size of the CLI's report has no use here.
std::map<std::string, QString> verifyGroups()
{
    const QString main = QObject::tr("Verification"), more = QObject::tr("Checks and meshing");
    return {{"resolution", main},          {"tolerance", main},        {"max-gouge", main},
            {"min-within", main},          {"chord-tolerance", more},  {"search-distance", more},
            {"crash-volume", more},        {"collision-spacing", more}, {"holder-spacing", more},
            {"park-height", more},         {"mesh-cell", more}};
}

QString setupName(const cam::VerifySetup& s) { return QString::fromStdString(s.name); }

} // namespace

SimulatePanel::SimulatePanel(ModelView* view, QWidget* parent)
    : QWidget(parent), view_(view), verifyButton_(new QPushButton(tr("Verify"), this)),
      cancelButton_(new QPushButton(tr("Cancel"), this)), status_(new QLabel(this)), summary_(new QLabel(this)),
      findings_(new QTreeWidget(this)), showPart_(new QRadioButton(tr("Deviation"), this)),
      showPlayback_(new QRadioButton(tr("Playback"), this)), playbackLabel_(new QLabel(this)),
      slider_(new QSlider(Qt::Horizontal, this)), playButton_(new QToolButton(this)), speedBox_(new QComboBox(this)),
      gcode_(new QPlainTextEdit(this)), timer_(new QTimer(this))
{
    // Parameters: the verification's, then the playback's own stock cell.
    auto* form = new QWidget;
    auto* formLayout = new QVBoxLayout(form);
    formLayout->setContentsMargins(4, 4, 4, 4);
    std::vector<core::ParamInfo> infos;
    for (const core::ParamInfo& info : cam::verifyParamTable().infos())
        if (info.name != "image-size") infos.push_back(info);
    verifyEditors_.addGrouped(infos, verifyGroups(), form, formLayout);
    verifyEditors_.resetToDefaults();
    verifyEditors_.set("resolution", kGuiResolution, [](const std::string& n, const std::string& t) {
        cam::VerifyParams check;
        cam::verifyParamTable().set(check, n, t);
    });

    auto* verifyRow = new QHBoxLayout;
    verifyButton_->setObjectName(QStringLiteral("verifyButton"));
    verifyButton_->setDefault(true);
    verifyButton_->setToolTip(tr("Simulate every program on one stock and compare it with the model, as "
                                 "`fresa verify` does (runs in the background)"));
    cancelButton_->setObjectName(QStringLiteral("cancelVerifyButton"));
    verifyRow->addWidget(verifyButton_, 1);
    verifyRow->addWidget(cancelButton_);
    connect(verifyButton_, &QPushButton::clicked, this, [this] { verify(); });
    connect(cancelButton_, &QPushButton::clicked, this, &SimulatePanel::cancel);
    status_->setObjectName(QStringLiteral("simulateStatus"));
    status_->setWordWrap(true);
    summary_->setObjectName(QStringLiteral("verifySummary"));
    summary_->setWordWrap(true);
    summary_->setTextFormat(Qt::RichText);
    summary_->setTextInteractionFlags(Qt::TextSelectableByMouse);

    findings_->setObjectName(QStringLiteral("findingList"));
    findings_->setHeaderLabels({tr("Kind"), tr("Setup"), tr("Line"), tr("What")});
    findings_->setRootIsDecorated(false);
    findings_->setUniformRowHeights(true);
    findings_->setMinimumHeight(110);
    findings_->header()->setStretchLastSection(true);
    connect(findings_, &QTreeWidget::currentItemChanged, this, [this](QTreeWidgetItem* item) {
        if (item) selectFinding(findings_->indexOfTopLevelItem(item));
    });

    // Playback.
    auto* layerGroup = new QButtonGroup(this);
    layerGroup->addButton(showPart_);
    layerGroup->addButton(showPlayback_);
    showPart_->setObjectName(QStringLiteral("showDeviation"));
    showPlayback_->setObjectName(QStringLiteral("showPlayback"));
    showPart_->setToolTip(tr("The verified part coloured by its deviation from the model"));
    showPlayback_->setToolTip(tr("The stock as the playback has cut it, with the tool"));
    showPlayback_->setChecked(true);
    connect(showPlayback_, &QRadioButton::toggled, this, [this](bool on) { setLayer(on); });
    playbackLabel_->setObjectName(QStringLiteral("playbackLabel"));
    slider_->setObjectName(QStringLiteral("playbackSlider"));
    slider_->setRange(0, 0);
    slider_->setTracking(true);
    connect(slider_, &QSlider::valueChanged, this, [this](int v) {
        if (static_cast<std::size_t>(v) != position_) seek(static_cast<std::size_t>(v));
    });
    playButton_->setObjectName(QStringLiteral("playButton"));
    playButton_->setText(tr("Play"));
    playButton_->setToolButtonStyle(Qt::ToolButtonTextBesideIcon);
    playButton_->setIcon(style()->standardIcon(QStyle::SP_MediaPlay));
    connect(playButton_, &QToolButton::clicked, this, [this] { playing() ? pause() : play(); });
    speedBox_->setObjectName(QStringLiteral("playbackSpeed"));
    for (int s : {20, 100, 500, 2000, 10000}) speedBox_->addItem(tr("%1 blocks/s").arg(s), s);
    speedBox_->setCurrentIndex(2);
    speed_ = 500;
    connect(speedBox_, qOverload<int>(&QComboBox::currentIndexChanged), this,
            [this](int i) { setSpeed(speedBox_->itemData(i).toDouble()); });
    auto* playRow = new QHBoxLayout;
    playRow->addWidget(playButton_);
    playRow->addWidget(slider_, 1);
    playRow->addWidget(speedBox_);
    auto* layerRow = new QHBoxLayout;
    layerRow->addWidget(new QLabel(tr("Show:"), this));
    layerRow->addWidget(showPlayback_);
    layerRow->addWidget(showPart_);
    layerRow->addStretch(1);
    auto* playbackBox = new QGroupBox(tr("Playback"), this);
    auto* playbackLayout = new QVBoxLayout(playbackBox);
    playbackLayout->addLayout(layerRow);
    playbackLayout->addWidget(playbackLabel_);
    playbackLayout->addLayout(playRow);
    auto* cellRows = new QFormLayout;
    playbackEditors_.add(playbackCellInfo(), playbackBox, cellRows);
    playbackEditors_.set(playbackCellInfo().name, playbackCellInfo().defaultText, [](const std::string&, const std::string&) {});
    playbackLayout->addLayout(cellRows);
    if (auto* cell = qobject_cast<QDoubleSpinBox*>(playbackEditors_.widget(playbackCellInfo().name)))
        connect(cell, &QDoubleSpinBox::editingFinished, this, &SimulatePanel::restartPlayback);
    timer_->setInterval(40);
    connect(timer_, &QTimer::timeout, this, &SimulatePanel::tick);

    gcode_->setObjectName(QStringLiteral("gcodeView"));
    gcode_->setReadOnly(true);
    gcode_->setLineWrapMode(QPlainTextEdit::NoWrap);
    gcode_->setFont(QFontDatabase::systemFont(QFontDatabase::FixedFont));
    gcode_->setPlaceholderText(tr("The G-code of the selected finding or of the playback"));

    auto* top = new QWidget(this);
    auto* topLayout = new QVBoxLayout(top);
    topLayout->setContentsMargins(0, 0, 0, 0);
    auto* scroll = new QScrollArea(top);
    formLayout->addStretch(1);
    scroll->setWidget(form);
    scroll->setWidgetResizable(true);
    scroll->setFrameShape(QFrame::NoFrame);
    topLayout->addWidget(scroll, 2);
    topLayout->addLayout(verifyRow);
    topLayout->addWidget(status_);
    topLayout->addWidget(summary_);
    topLayout->addWidget(findings_, 2);
    topLayout->addWidget(playbackBox);
    auto* splitter = new QSplitter(Qt::Vertical, this);
    splitter->addWidget(top);
    splitter->addWidget(gcode_);
    splitter->setStretchFactor(0, 3);
    splitter->setStretchFactor(1, 1);
    auto* layout = new QVBoxLayout(this);
    layout->setContentsMargins(4, 4, 4, 4);
    layout->addWidget(splitter);

    connect(&preparer_, &PrepareWorker::finished, this, &SimulatePanel::onPrepared);
    connect(&preparer_, &PrepareWorker::failed, this, [this](const QString& message) {
        prepareProgress_.reset();
        pendingVerify_ = false;
        status_->setText(tr("Cannot simulate this job: %1").arg(message));
        Q_EMIT progressEnded();
        updateState();
        Q_EMIT prepareFailed(message);
    });
    connect(&preparer_, &PrepareWorker::cancelled, this, [this] {
        prepareProgress_.reset();
        const bool wanted = pendingVerify_;
        pendingVerify_ = false;
        status_->setText(tr("Cancelled: press Verify to read the job again"));
        Q_EMIT progressEnded();
        updateState();
        if (wanted) Q_EMIT verifyCancelled();
    });
    connect(&verifier_, &VerifyWorker::finished, this, &SimulatePanel::onVerified);
    connect(&verifier_, &VerifyWorker::failed, this, [this](const QString& message) {
        verifyProgress_.reset();
        status_->setText(tr("Verification failed: %1").arg(message));
        Q_EMIT progressEnded();
        updateState();
        Q_EMIT verifyFailed(message);
    });
    connect(&verifier_, &VerifyWorker::cancelled, this, [this] {
        verifyProgress_.reset();
        status_->setText(outcome_ ? tr("Verification cancelled; the previous result is still shown")
                                  : tr("Verification cancelled"));
        Q_EMIT progressEnded();
        updateState();
        Q_EMIT verifyCancelled();
    });
    connect(&playback_, &PlaybackWorker::frame, this, [this](std::shared_ptr<const PlaybackFrame> f) {
        frame_ = std::move(f);
        view_->setPlaybackStock(frame_->stock);
        Q_EMIT playbackFrame(frame_->position);
    });
    connect(&playback_, &PlaybackWorker::failed, this,
            [this](const QString& message) { status_->setText(tr("Playback stopped: %1").arg(message)); });
    clearJob();
}

SimulatePanel::~SimulatePanel() = default;

PlaybackParams SimulatePanel::playbackParams() const
{
    PlaybackParams p;
    p.resolution = core::parseNumber(playbackEditors_.values().at(playbackCellInfo().name), "--playback-cell");
    return p;
}

cam::VerifyParams SimulatePanel::verifyParams() const
{
    cam::VerifyParams p;
    p.resolution = core::parseNumber(kGuiResolution, "resolution");
    verifyEditors_.forEach([&](const std::string& name, const std::string& text) { cam::verifyParamTable().set(p, name, text); });
    return p;
}

bool SimulatePanel::setValue(const std::string& name, const std::string& text)
{
    if (name == playbackCellInfo().name) {
        const double v = core::parseNumber(text, "--" + name);
        if (!(v >= playbackCellInfo().min && v <= playbackCellInfo().max))
            throw core::UsageError("--playback-cell: " + text + " mm is outside [0.1, 5] mm");
        playbackEditors_.set(name, text, [](const std::string&, const std::string&) {});
        restartPlayback();
        return true;
    }
    return verifyEditors_.set(name, text, [](const std::string& n, const std::string& t) {
        cam::VerifyParams check;
        cam::verifyParamTable().set(check, n, t);
    });
}

QWidget* SimulatePanel::editor(const std::string& name) const
{
    if (QWidget* w = verifyEditors_.widget(name)) return w;
    return playbackEditors_.widget(name);
}

void SimulatePanel::setJob(std::shared_ptr<const JobOutcome> job)
{
    clearJob();
    if (!job) return;
    job_ = std::move(job);
    ++jobId_;
    view_->setSimulationStock(job_->plan.stock.diameter, job_->plan.stock.length);
    view_->setSimulationTitle(tr("Reading the job…").toStdString());
    if (!stage_.isValid()) {
        status_->setText(tr("Cannot simulate: no temporary folder (%1)").arg(stage_.errorString()));
        updateState();
        return;
    }
    cam::VerifyParams defaults;
    try {
        defaults = verifyParams();
    } catch (const core::Error&) {
        // A bad editor value: the interpretation uses the declared defaults, Verify says why.
    }
    prepareProgress_ = preparer_.run(job_, stage_.path().toStdString(), jobId_, defaults.chordTolerance,
                                     defaults.parkHeight);
    status_->setText(tr("Reading the job's programs…"));
    Q_EMIT progressStarted(prepareProgress_, tr("Preparing the simulation"));
    updateState();
}

void SimulatePanel::clearJob()
{
    pause();
    preparer_.invalidate();
    verifier_.invalidate();
    if (prepareProgress_ || verifyProgress_) Q_EMIT progressEnded();
    prepareProgress_.reset();
    verifyProgress_.reset();
    pendingVerify_ = false;
    pendingRestore_.reset();
    playback_.stop();
    ++jobId_;
    job_.reset();
    input_.reset();
    outcome_.reset();
    frame_.reset();
    position_ = 0;
    playhead_ = 0;
    shownProgram_ = -1;
    highlightedLine_ = 0;
    {
        const QSignalBlocker block(slider_);
        slider_->setRange(0, 0);
        slider_->setValue(0);
    }
    {
        const QSignalBlocker block(findings_);
        findings_->clear();
    }
    gcode_->clear();
    summary_->setText(tr("No verification yet."));
    playbackLabel_->setText(tr("No job: make the toolpaths first (Toolpaths workspace)."));
    status_->clear();
    view_->clearSimulation();
    updateState();
}

void SimulatePanel::onPrepared(const std::shared_ptr<SimulationInput>& input)
{
    prepareProgress_.reset();
    Q_EMIT progressEnded();
    if (!job_ || input->jobId != jobId_) {  // a newer job is on screen (the worker drops these too)
        updateState();
        return;
    }
    input_ = input;
    {
        const QSignalBlocker block(slider_);
        slider_->setRange(0, static_cast<int>(std::min<std::size_t>(input_->steps.size(), INT32_MAX)));
        slider_->setValue(0);
    }
    status_->setText(tr("%1 programs, %2 blocks with motion (read in %3 s)")
                         .arg(input_->input.setups.size())
                         .arg(QString::fromStdString(count(input_->steps.size())))
                         .arg(QString::fromStdString(fixed(input_->seconds, 2))));
    position_ = 0;
    restartPlayback();
    setLayer(showPlayback_->isChecked());
    updateState();
    Q_EMIT prepared();
    if (pendingRestore_) applyRestored();
    if (pendingVerify_) {
        pendingVerify_ = false;
        startVerify();
    }
}

std::shared_ptr<QtProgress> SimulatePanel::verify()
{
    if (!job_) return nullptr;
    try {
        (void)verifyParams();
    } catch (const core::Error& e) {
        const QString message = QString::fromStdString(e.what());
        status_->setText(message);
        Q_EMIT verifyFailed(message);
        return nullptr;
    }
    if (!input_) {
        // Still reading (or the reading was cancelled: read again).
        if (!preparer_.busy()) {
            const std::shared_ptr<const JobOutcome> job = job_;
            setJob(job);
        }
        pendingVerify_ = true;
        updateState();
        return nullptr;
    }
    startVerify();
    return verifyProgress_;
}

void SimulatePanel::startVerify()
{
    cam::VerifyParams params;
    try {
        params = verifyParams();
    } catch (const core::Error& e) {
        Q_EMIT verifyFailed(QString::fromStdString(e.what()));
        return;
    }
    if (verifyProgress_) Q_EMIT progressEnded();
    verifyProgress_ = verifier_.run(input_, params);
    status_->setText(tr("Verifying at %1 mm…").arg(QString::fromStdString(core::formatNumber(params.resolution))));
    Q_EMIT progressStarted(verifyProgress_, tr("Verifying the job"));
    updateState();
}

void SimulatePanel::cancel()
{
    if (prepareProgress_) prepareProgress_->requestCancel();
    if (verifyProgress_) verifyProgress_->requestCancel();
}

void SimulatePanel::onVerified(const std::shared_ptr<VerifyOutcome>& outcome)
{
    verifyProgress_.reset();
    Q_EMIT progressEnded();
    if (outcome->input != input_) {  // verified an earlier job
        updateState();
        return;
    }
    showVerification(outcome, tr("Verified in %1 s").arg(QString::fromStdString(fixed(outcome->seconds, 1))));
    Q_EMIT verified();
}

bool SimulatePanel::restoreVerification(cam::VerifyReport report)
{
    if (!job_) return false;
    pendingRestore_ = std::move(report);
    if (input_) applyRestored();
    return true;
}

void SimulatePanel::applyRestored()
{
    cam::VerifyReport report = std::move(*pendingRestore_);
    pendingRestore_.reset();
    // The editors show the parameters the verification ran with.
    for (const auto& [name, value] : cam::verifyParamTable().values(report.params)) {
        try {
            setValue(name, value);
        } catch (const core::Error&) {
            // A value this panel's editor cannot show (readVerifyReport checked the range).
        }
    }
    auto outcome = std::make_shared<VerifyOutcome>();
    outcome->input = input_;
    outcome->params = report.params;
    outcome->result = std::move(report.result);
    const core::Mesh& model = input_->input.model;
    if (outcome->result.deviation.size() == model.vertexCount())
        outcome->partDeviation = transferDeviation(model, outcome->result.deviation, outcome->result.simulated);
    else
        outcome->partDeviation.assign(outcome->result.simulated.vertexCount(), 0.0);
    showVerification(std::move(outcome), tr("Verification read from the project (not run again)"));
    Q_EMIT verificationRestored();
}

void SimulatePanel::showVerification(std::shared_ptr<const VerifyOutcome> outcome, const QString& status)
{
    outcome_ = std::move(outcome);
    const cam::VerifyResult& r = outcome_->result;
    view_->setSimulatedPart(r.simulated, outcome_->partDeviation, outcome_->params.tolerance);
    view_->hideFindingMarker();
    showSummary();
    {
        const QSignalBlocker block(findings_);
        findings_->clear();
        for (const cam::VerifyFinding& f : r.findings) {
            auto* item = new QTreeWidgetItem(findings_);
            item->setText(0, QString::fromLatin1(cam::findingKindName(f.kind)));
            item->setText(1, QString::number(f.setup));
            item->setText(2, f.line > 0 ? QString::number(f.line) : QStringLiteral("-"));
            item->setText(3, QString::fromStdString(f.message));
            item->setToolTip(3, QString::fromStdString(f.program + ": " + f.message));
        }
        for (int c = 0; c < 3; ++c) findings_->resizeColumnToContents(c);
    }
    status_->setText(status);
    showPart_->setChecked(true);  // setLayer(false) through the toggle
    setLayer(false);
    updateState();
}

void SimulatePanel::showSummary()
{
    const cam::VerifyResult& r = outcome_->result;
    const cam::VerifyParams& p = outcome_->params;
    std::size_t findings = 0;
    for (auto c : r.findingCounts) findings += c;
    const QString verdict = r.passed ? tr("<b style='color:#2f855a'>PASSED</b>") : tr("<b style='color:#c53030'>FAILED</b>");
    const auto num = [](double v, int d) { return QString::fromStdString(fixed(v, d)); };
    QString text = verdict + QStringLiteral("<br>");
    text += tr("Within ±%1 mm: <b>%2 %</b> of the reachable surface (target ≥ %3 %)")
                .arg(QString::fromStdString(core::formatNumber(p.tolerance)), num(r.reachableWithinShare, 2),
                     num(p.minWithinShare, 1)) +
            QStringLiteral("<br>");
    text += tr("Deepest gouge: <b>%1 mm</b> (limit %2 mm)").arg(num(r.maxGouge, 3), num(p.maxGouge, 3)) +
            QStringLiteral("<br>");
    text += tr("Leftover: <b>%1 mm²</b> missed, %2 mm² on faces declared unreachable")
                .arg(num(r.realLeftoverArea, 1), num(r.declaredLeftoverArea, 1)) +
            QStringLiteral("<br>");
    text += tr("Findings: <b>%1</b>").arg(findings) + QStringLiteral("<br>");
    text += tr("%1 moves, removed %2 of %3 mm³ at %4 mm")
                .arg(QString::fromStdString(count(r.moves)), num(r.stockVolume - r.finalVolume, 0),
                     num(r.stockVolume, 0), QString::fromStdString(core::formatNumber(p.resolution)));
    for (const std::string& n : r.notes) text += QStringLiteral("<br><i>") + QString::fromStdString(n).toHtmlEscaped() + QStringLiteral("</i>");
    summary_->setText(text);
}

std::size_t SimulatePanel::positionCount() const { return input_ ? input_->steps.size() : 0; }

void SimulatePanel::seek(std::size_t position)
{
    if (!input_) return;
    position_ = std::min(position, input_->steps.size());
    if (!playing()) playhead_ = static_cast<double>(position_);
    {
        const QSignalBlocker block(slider_);
        slider_->setValue(static_cast<int>(position_));
    }
    playback_.seek(position_);
    if (!showPlayback_->isChecked()) {
        const QSignalBlocker block(showPlayback_);
        showPlayback_->setChecked(true);
        setLayer(true);
    }
    showPose();
}

void SimulatePanel::play()
{
    if (!input_ || input_->steps.empty()) return;
    if (position_ >= input_->steps.size()) seek(0);
    playhead_ = static_cast<double>(position_);
    clock_.start();
    timer_->start();
    updateState();
}

void SimulatePanel::pause()
{
    timer_->stop();
    updateState();
}

bool SimulatePanel::playing() const { return timer_->isActive(); }

void SimulatePanel::setSpeed(double stepsPerSecond)
{
    if (stepsPerSecond > 0) speed_ = stepsPerSecond;
}

void SimulatePanel::tick()
{
    if (!input_) {
        pause();
        return;
    }
    const double dt = static_cast<double>(clock_.restart()) / 1000.0;
    playhead_ = std::min(playhead_ + speed_ * std::min(dt, 0.25), static_cast<double>(input_->steps.size()));
    const auto target = static_cast<std::size_t>(playhead_);
    if (target != position_) seek(target);
    if (position_ >= input_->steps.size()) pause();
}

void SimulatePanel::restartPlayback()
{
    if (!input_) return;
    PlaybackParams params;
    try {
        params = playbackParams();
    } catch (const core::Error&) {
    }
    playback_.start(input_, params);
    playback_.seek(position_);
    showPose();
}

void SimulatePanel::setLayer(bool playback)
{
    view_->setSimulationLayer(playback ? ModelView::SimulationLayer::Playback : ModelView::SimulationLayer::Part);
    if (playback) showPose();
    else {
        view_->setSimulationFrame(Eigen::Isometry3d::Identity());  // the stock frame
        view_->hideSimulationTool();
        view_->setSimulationTitle(outcome_ ? tr("Deviation from the model (stock frame)").toStdString()
                                           : tr("Press Verify for the deviation map").toStdString());
    }
}

void SimulatePanel::showPose()
{
    if (!input_ || input_->steps.empty()) return;
    const SimulationPose pose = input_->poseAt(position_);
    const cam::VerifySetup& setup = input_->input.setups[static_cast<std::size_t>(pose.setup)];
    const QString where = tr("Setup %1/%2 %3 · line %4 · A %5° · block %6 of %7")
                              .arg(pose.setup + 1)
                              .arg(input_->input.setups.size())
                              .arg(setupName(setup))
                              .arg(pose.line)
                              .arg(QString::fromStdString(fixed(pose.position.a, 1)))
                              .arg(position_)
                              .arg(input_->steps.size());
    playbackLabel_->setText(where);
    if (showPlayback_->isChecked()) {
        view_->setSimulationFrame(stockToWork(setup, pose.position.a));
        if (const cam::VerifyTool* tool = input_->tool(pose.tool))
            view_->setSimulationTool({pose.position.x, pose.position.y, pose.position.z}, tool->cutter, tool->stickout);
        else view_->hideSimulationTool();
        view_->setSimulationTitle(where.toStdString());
    }
    showProgram(pose.setup, pose.line);
}

void SimulatePanel::showProgram(int setup, int line)
{
    if (!input_ || setup < 0 || static_cast<std::size_t>(setup) >= input_->programText.size()) return;
    if (setup != shownProgram_) {
        gcode_->setPlainText(QString::fromStdString(input_->programText[static_cast<std::size_t>(setup)]));
        shownProgram_ = setup;
        highlightedLine_ = -1;
    }
    if (line == highlightedLine_) return;
    highlightedLine_ = line;
    QList<QTextEdit::ExtraSelection> marks;
    if (line > 0) {
        const QTextBlock block = gcode_->document()->findBlockByNumber(line - 1);
        if (block.isValid()) {
            QTextEdit::ExtraSelection mark;
            mark.format.setBackground(QColor(255, 214, 90));
            mark.format.setProperty(QTextFormat::FullWidthSelection, true);
            mark.cursor = QTextCursor(block);
            marks.append(mark);
            gcode_->setTextCursor(QTextCursor(block));
            gcode_->centerCursor();
        }
    }
    gcode_->setExtraSelections(marks);
}

int SimulatePanel::findingCount() const { return outcome_ ? static_cast<int>(outcome_->result.findings.size()) : 0; }

int SimulatePanel::selectedFinding() const
{
    QTreeWidgetItem* item = findings_->currentItem();
    return item ? findings_->indexOfTopLevelItem(item) : -1;
}

bool SimulatePanel::selectFinding(int row)
{
    if (!outcome_ || row < 0 || row >= findingCount()) return false;
    if (findings_->currentItem() != findings_->topLevelItem(row)) {
        const QSignalBlocker block(findings_);
        findings_->setCurrentItem(findings_->topLevelItem(row));
    }
    const cam::VerifyFinding& f = outcome_->result.findings[static_cast<std::size_t>(row)];
    const auto& setups = input_->input.setups;
    int k = -1;
    for (std::size_t s = 0; s < setups.size(); ++s)
        if (setups[s].index == f.setup) k = static_cast<int>(s);
    if (k < 0) return true;
    if (f.hasWhere) view_->setFindingMarker(f.where);
    else view_->hideFindingMarker();
    // The playback follows to that block (the stock catches up in the background), but the
    // view stays on the layer it shows: the marker is drawn on either.
    position_ = input_->positionOfLine(k, f.line);
    playhead_ = static_cast<double>(position_);
    {
        const QSignalBlocker block(slider_);
        slider_->setValue(static_cast<int>(position_));
    }
    playback_.seek(position_);
    if (showPlayback_->isChecked()) showPose();
    showProgram(k, f.line);
    return true;
}

void SimulatePanel::updateState()
{
    const bool busy = preparer_.busy() || verifier_.busy();
    verifyButton_->setEnabled(job_ != nullptr && !verifier_.busy() && !pendingVerify_);
    verifyButton_->setText(verifier_.busy() || pendingVerify_ ? tr("Verifying…") : tr("Verify"));
    cancelButton_->setEnabled(busy);
    const bool canPlay = input_ && !input_->steps.empty();
    slider_->setEnabled(canPlay);
    playButton_->setEnabled(canPlay);
    playButton_->setText(playing() ? tr("Pause") : tr("Play"));
    playButton_->setIcon(style()->standardIcon(playing() ? QStyle::SP_MediaPause : QStyle::SP_MediaPlay));
    showPart_->setEnabled(outcome_ != nullptr);
}

} // namespace fresa::app
