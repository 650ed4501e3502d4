// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/job_panel.hpp"

#include "gui/job_worker.hpp"
#include "gui/param_editors.hpp"
#include "gui/swatch.hpp"
#include "gui/text_format.hpp"
#include "gui/tool_library_dialog.hpp"

#include "fresa/core/error.hpp"
#include "fresa/machine/profile.hpp"
#include "fresa/machine/tool_library.hpp"

#include <QCheckBox>
#include <QColor>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QIcon>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QLocale>
#include <QPainter>
#include <QPixmap>
#include <QMessageBox>
#include <QPushButton>
#include <QStandardPaths>
#include <QScrollArea>
#include <QSignalBlocker>
#include <QSpinBox>
#include <QStyle>
#include <QSplitter>
#include <QToolButton>
#include <QTreeWidget>
#include <QVBoxLayout>

#include <algorithm>
#include <climits>
#include <cmath>

namespace fresa::app {
namespace {

QString qs(const std::string& s) { return QString::fromStdString(s); }

/// The group of each parameter, from the tables that declare it (a new parameter lands in
/// its table's group).
std::map<std::string, QString> groupOfParameter()
{
    std::map<std::string, QString> group;
    const auto add = [&](const std::vector<core::ParamInfo>& infos, const QString& title) {
        for (const auto& i : infos) group.emplace(i.name, title);
    };
    add(cam::jobParamTable().infos(), QObject::tr("Job"));
    add(cam::roughingParamTable().infos(), QObject::tr("Roughing"));
    add(cam::finishingParamTable().infos(), QObject::tr("Finishing"));
    add(cam::rotaryParamTable().infos(), QObject::tr("Rotary finishing"));
    return group;
}



/// "1 h 05 min", "12.5 min", "40 s".
QString duration(double seconds)
{
    if (!(seconds >= 0)) return QStringLiteral("–");
    if (seconds < 60) return QStringLiteral("%1 s").arg(qs(fixed(seconds, 0)));
    if (seconds < 3600) return QStringLiteral("%1 min").arg(qs(fixed(seconds / 60.0, 1)));
    const long minutes = std::lround(seconds / 60.0);
    return QStringLiteral("%1 h %2 min").arg(minutes / 60).arg(minutes % 60, 2, 10, QLatin1Char('0'));
}

const char* const defaultMachine = "stepcraft-2840-4th-axis";

} // namespace

JobPanel::JobPanel(const std::filesystem::path& resources, QWidget* parent)
    : QWidget(parent), resources_(resources), infos_(cam::jobParameterInfos()), machine_(new QComboBox(this)),
      post_(new QComboBox(this)), runButton_(new QPushButton(tr("Make toolpaths"), this)),
      resetButton_(new QPushButton(tr("Reset to defaults"), this)),
      exportButton_(new QPushButton(tr("Export job folder…"), this)), previous_(new QToolButton(this)),
      next_(new QToolButton(this)), summary_(new QLabel(this)), setups_(new QTreeWidget(this)),
      operations_(new QTreeWidget(this)), warnings_(new QListWidget(this))
{
    // Machine and post.
    machine_->setObjectName(QStringLiteral("machine"));
    machine_->setToolTip(tr("Machine profile (resources/machines): travels, rotary axis, accelerations, "
                            "spindle; the toolpaths are checked against it and timed with it"));
    std::vector<std::string> profiles;
    if (!resources_.empty()) profiles = machine::listProfiles(resources_ / "machines");
    for (const auto& p : profiles) machine_->addItem(qs(p));
    if (profiles.empty()) {
        machine_->addItem(tr("(no machine profiles found)"));
        machine_->setEnabled(false);
    } else {
        machine_->setCurrentIndex(std::max(0, machine_->findText(QLatin1String(defaultMachine))));
    }
    post_->setObjectName(QStringLiteral("post"));
    post_->setToolTip(tr("G-code dialect of the exported programs; the machine default is the profile's post"));
    post_->addItem(tr("machine default"), QString());
    for (gcode::Dialect d : {gcode::Dialect::Uccnc, gcode::Dialect::GrblHal, gcode::Dialect::Grbl, gcode::Dialect::LinuxCnc}) {
        const QString name = qs(std::string(gcode::dialectName(d)));
        post_->addItem(name, name);
    }
    auto* machineRows = new QFormLayout;
    machineRows->setFieldGrowthPolicy(QFormLayout::AllNonFixedFieldsGrow);
    machineRows->addRow(tr("Machine"), machine_);
    machineRows->addRow(tr("Post"), post_);
    // The tool library: which file, and its editor.
    toolLibrary_ = new QLabel(this);
    toolLibrary_->setObjectName(QStringLiteral("toolLibraryLabel"));
    auto* editTools = new QPushButton(tr("Edit…"), this);
    editTools->setObjectName(QStringLiteral("editToolsButton"));
    editTools->setToolTip(tr("Edit the cutters, holders and feeds and speeds; saved as your own tool library"));
    connect(editTools, &QPushButton::clicked, this, [this] { editToolLibrary(); });
    auto* toolsRow = new QHBoxLayout;
    toolsRow->addWidget(toolLibrary_, 1);
    toolsRow->addWidget(editTools);
    machineRows->addRow(tr("Tools"), toolsRow);
    updateToolLibraryLabel();

    // Parameters, one group per table.
    auto* form = new QWidget;
    auto* formLayout = new QVBoxLayout(form);
    formLayout->setContentsMargins(4, 4, 4, 4);
    editors_.addGrouped(infos_, groupOfParameter(), form, formLayout);
    formLayout->addStretch(1);
    auto* scroll = new QScrollArea(this);
    scroll->setWidget(form);
    scroll->setWidgetResizable(true);
    scroll->setFrameShape(QFrame::NoFrame);

    runButton_->setObjectName(QStringLiteral("makeToolpathsButton"));
    runButton_->setDefault(true);
    resetButton_->setObjectName(QStringLiteral("resetButton"));
    exportButton_->setObjectName(QStringLiteral("exportButton"));
    exportButton_->setToolTip(tr("Write the programs, setup-sheet.html, job.json and the plan into a folder"));
    connect(runButton_, &QPushButton::clicked, this, [this] { Q_EMIT jobRequested(); });
    connect(resetButton_, &QPushButton::clicked, this, &JobPanel::resetToDefaults);
    connect(exportButton_, &QPushButton::clicked, this, [this] { Q_EMIT exportRequested(); });
    auto* buttons = new QHBoxLayout;
    buttons->addWidget(runButton_, 1);
    buttons->addWidget(resetButton_);

    // The setup stepper.
    setups_->setObjectName(QStringLiteral("setupList"));
    setups_->setColumnCount(4);
    setups_->setHeaderLabels({tr("#"), tr("Setup"), tr("A"), tr("Time")});
    setups_->setRootIsDecorated(false);
    setups_->setUniformRowHeights(true);
    setups_->header()->setStretchLastSection(false);
    setups_->header()->setSectionResizeMode(0, QHeaderView::ResizeToContents);
    setups_->header()->setSectionResizeMode(1, QHeaderView::Stretch);
    setups_->header()->setSectionResizeMode(2, QHeaderView::ResizeToContents);
    setups_->header()->setSectionResizeMode(3, QHeaderView::ResizeToContents);
    setups_->setMinimumHeight(120);
    connect(setups_, &QTreeWidget::currentItemChanged, this, [this](QTreeWidgetItem* item, QTreeWidgetItem*) {
        const int index = item != nullptr ? setups_->indexOfTopLevelItem(item) : -1;
        previous_->setEnabled(index > 0);
        next_->setEnabled(index >= 0 && index + 1 < setups_->topLevelItemCount());
        showOperations(index);
        if (index >= 0) Q_EMIT setupSelected(index);
    });
    previous_->setObjectName(QStringLiteral("previousSetup"));
    next_->setObjectName(QStringLiteral("nextSetup"));
    previous_->setArrowType(Qt::LeftArrow);
    next_->setArrowType(Qt::RightArrow);
    previous_->setToolTip(tr("Previous setup (the order the job is run in)"));
    next_->setToolTip(tr("Next setup"));
    connect(previous_, &QToolButton::clicked, this, [this] { selectSetup(selectedSetup() - 1); });
    connect(next_, &QToolButton::clicked, this, [this] { selectSetup(selectedSetup() + 1); });
    auto* stepper = new QHBoxLayout;
    stepper->addWidget(new QLabel(tr("<b>Setups</b>"), this), 1);
    stepper->addWidget(previous_);
    stepper->addWidget(next_);

    operations_->setObjectName(QStringLiteral("operationList"));
    operations_->setColumnCount(4);
    operations_->setHeaderLabels({tr("Operation"), tr("Tool"), tr("Feed"), tr("Cut")});
    operations_->setRootIsDecorated(false);
    operations_->setUniformRowHeights(true);
    operations_->header()->setStretchLastSection(false);
    operations_->header()->setSectionResizeMode(0, QHeaderView::Stretch);
    operations_->header()->setSectionResizeMode(1, QHeaderView::ResizeToContents);
    operations_->header()->setSectionResizeMode(2, QHeaderView::ResizeToContents);
    operations_->header()->setSectionResizeMode(3, QHeaderView::ResizeToContents);
    operations_->setMinimumHeight(70);

    summary_->setObjectName(QStringLiteral("jobSummary"));
    summary_->setWordWrap(true);
    summary_->setTextFormat(Qt::RichText);
    summary_->setTextInteractionFlags(Qt::TextSelectableByMouse);
    warnings_->setObjectName(QStringLiteral("jobWarnings"));
    warnings_->setWordWrap(true);
    warnings_->setMinimumHeight(50);
    warnings_->setToolTip(tr("The job's warnings; those of one setup start with its name"));

    auto* results = new QWidget(this);
    auto* resultsLayout = new QVBoxLayout(results);
    resultsLayout->setContentsMargins(0, 0, 0, 0);
    resultsLayout->addWidget(summary_);
    resultsLayout->addLayout(stepper);
    resultsLayout->addWidget(setups_, 3);
    resultsLayout->addWidget(operations_, 2);
    resultsLayout->addWidget(warnings_, 2);
    resultsLayout->addWidget(exportButton_);

    auto* top = new QWidget(this);
    auto* topLayout = new QVBoxLayout(top);
    topLayout->setContentsMargins(0, 0, 0, 0);
    topLayout->addLayout(machineRows);
    topLayout->addWidget(scroll, 1);
    topLayout->addLayout(buttons);
    auto* splitter = new QSplitter(Qt::Vertical, this);
    splitter->addWidget(top);
    splitter->addWidget(results);
    splitter->setStretchFactor(0, 2);
    splitter->setStretchFactor(1, 3);
    splitter->setChildrenCollapsible(false);

    auto* layout = new QVBoxLayout(this);
    layout->setContentsMargins(6, 6, 6, 6);
    layout->addWidget(splitter);

    resetToDefaults();
    clearOutcome();
    setState(false, false, false, false);
}

QWidget* JobPanel::editor(const std::string& name) const { return editors_.widget(name); }

std::map<std::string, std::string> JobPanel::values() const { return editors_.values(); }

cam::JobParams JobPanel::params() const
{
    cam::JobParams p;
    editors_.forEach([&](const std::string& name, const std::string& text) { cam::setJobParameter(p, name, text); });
    return p;
}

bool JobPanel::setValue(const std::string& name, const std::string& text)
{
    return editors_.set(name, text, [](const std::string& n, const std::string& t) {
        cam::JobParams check;
        cam::setJobParameter(check, n, t); // throws UsageError naming the range
    });
}

void JobPanel::resetToDefaults() { editors_.resetToDefaults(); }

std::filesystem::path JobPanel::userToolLibrary()
{
    return std::filesystem::path(QStandardPaths::writableLocation(QStandardPaths::AppConfigLocation).toStdString()) /
           "tools.json";
}

std::filesystem::path JobPanel::toolLibraryPath() const
{
    const std::filesystem::path user = userToolLibrary();
    std::error_code ec;
    if (std::filesystem::exists(user, ec)) return user;
    return resources_ / "tools" / "tools.json";
}

void JobPanel::updateToolLibraryLabel()
{
    const std::filesystem::path path = toolLibraryPath();
    const bool own = path == userToolLibrary();
    toolLibrary_->setText(own ? tr("your library (%1)").arg(qs(path.filename().string())) : tr("shipped library"));
    toolLibrary_->setToolTip(qs(path.string()));
}

bool JobPanel::editToolLibrary()
{
    machine::ToolLibrary library;
    try {
        library = machine::loadToolLibrary(toolLibraryPath());
    } catch (const core::Error& e) {
        QMessageBox::critical(this, tr("Cannot open the tool library"), QString::fromStdString(e.what()));
        return false;
    }
    ToolLibraryDialog dialog(std::move(library), userToolLibrary(), this);
    const bool saved = dialog.exec() == QDialog::Accepted;
    updateToolLibraryLabel();
    return saved;
}

void JobPanel::watch(ParamEdited onEdited)
{
    onEdited_ = onEdited;
    editors_.watch(std::move(onEdited));
    shownMachine_ = machineName();
    shownPost_ = post_->currentData().toString().toStdString();
    const auto report = [this](const char* name, std::string& shown, const std::string& now) {
        if (now == shown) return;
        ParamChange change{name, shown, now};
        shown = now;
        if (!quiet_ && onEdited_) onEdited_({change});
    };
    connect(machine_, qOverload<int>(&QComboBox::currentIndexChanged), this,
            [this, report](int) { report("machine", shownMachine_, machineName()); });
    connect(post_, qOverload<int>(&QComboBox::currentIndexChanged), this,
            [this, report](int) { report("post", shownPost_, post_->currentData().toString().toStdString()); });
}

bool JobPanel::setQuietly(const std::string& name, const std::string& text)
{
    struct Quiet {
        bool& flag;
        explicit Quiet(bool& f) : flag(f) { flag = true; }
        ~Quiet() { flag = false; }
    } quiet(quiet_);
    if (name == "machine") {
        const bool found = setMachine(text);
        shownMachine_ = machineName();
        return found;
    }
    if (name == "post") {
        setPost(text);
        shownPost_ = post_->currentData().toString().toStdString();
        return true;
    }
    if (editors_.widget(name) == nullptr) return false;
    cam::JobParams check;
    cam::setJobParameter(check, name, text);  // throws UsageError naming the range
    return editors_.setQuietly(name, text);
}

std::string JobPanel::machineName() const
{
    return machine_->isEnabled() ? machine_->currentText().toStdString() : std::string();
}

bool JobPanel::setMachine(const std::string& name)
{
    if (!machine_->isEnabled()) return false;
    const int index = machine_->findText(qs(name));
    if (index < 0) return false;
    machine_->setCurrentIndex(index);
    return true;
}

std::optional<gcode::Dialect> JobPanel::post() const
{
    const QString name = post_->currentData().toString();
    if (name.isEmpty()) return std::nullopt;
    return gcode::parseDialect(name.toStdString());
}

void JobPanel::setPost(const std::string& name)
{
    if (name.empty()) {
        post_->setCurrentIndex(0);
        return;
    }
    const gcode::Dialect d = gcode::parseDialect(name);  // throws UsageError listing the names
    post_->setCurrentIndex(std::max(0, post_->findData(qs(std::string(gcode::dialectName(d))))));
}

void JobPanel::setState(bool hasModel, bool planning, bool running, bool hasJob)
{
    const bool busy = planning || running;
    runButton_->setEnabled(hasModel && !busy);
    runButton_->setText(planning ? tr("Planning…") : running ? tr("Making toolpaths…") : tr("Make toolpaths"));
    runButton_->setToolTip(hasModel ? tr("Make the toolpaths of the current plan with these parameters (runs in the "
                                         "background; plans first when there is no plan yet)")
                                    : tr("Open a model first"));
    exportButton_->setEnabled(hasJob && !busy);
}

void JobPanel::clearOutcome()
{
    outcome_ = nullptr;
    {
        const QSignalBlocker block(setups_);
        setups_->clear();
    }
    operations_->clear();
    warnings_->clear();
    warnings_->hide();
    previous_->setEnabled(false);
    next_->setEnabled(false);
    summary_->setText(tr("<i>No toolpaths yet: press Make toolpaths (the Plan workspace's plan is used; "
                         "without one, the model is planned first).</i>"));
}

void JobPanel::showOutcome(const JobOutcome& outcome)
{
    outcome_ = &outcome;
    const cam::Job& job = outcome.job;
    const gcode::Dialect dialect = outcome.request.dialect;
    summary_->setText(tr("<b>%1 programs</b>, total <b>%2</b> estimated<br>"
                         "%3, %4, post %5; computed in %6 s")
                          .arg(job.setups.size())
                          .arg(duration(job.estimatedSeconds), qs(outcome.request.machine.name), qs(job.material),
                               qs(std::string(gcode::dialectName(dialect))), qs(fixed(outcome.seconds, 1))));
    {
        const QSignalBlocker block(setups_);
        setups_->clear();
        for (std::size_t i = 0; i < job.setups.size(); ++i) {
            const cam::Setup& s = job.setups[i];
            const QString angle = s.kind == cam::Setup::Kind::Side ? QStringLiteral("%1°").arg(qs(fixed(s.aDeg, 0)))
                                                                     : tr("end");
            auto* item = new QTreeWidgetItem(setups_, {QString::number(i + 1), qs(s.name), angle,
                                                       duration(s.estimatedSeconds)});
            item->setToolTip(1, qs(s.title));
            item->setTextAlignment(0, Qt::AlignRight | Qt::AlignVCenter);
            item->setTextAlignment(2, Qt::AlignRight | Qt::AlignVCenter);
            item->setTextAlignment(3, Qt::AlignRight | Qt::AlignVCenter);
            if (!s.warnings.empty()) item->setIcon(1, style()->standardIcon(QStyle::SP_MessageBoxWarning));
        }
    }
    warnings_->clear();
    for (const auto& w : job.warnings) warnings_->addItem(qs(w));
    // The job's own list already holds the setups' warnings prefixed "<name>: "; add any
    // a setup holds that the job does not.
    for (const cam::Setup& s : job.setups)
        for (const auto& w : s.warnings) {
            const QString text = qs(s.name + ": " + w);
            if (warnings_->findItems(text, Qt::MatchExactly).isEmpty() &&
                warnings_->findItems(qs(w), Qt::MatchExactly).isEmpty())
                warnings_->addItem(text);
        }
    for (int i = 0; i < warnings_->count(); ++i)
        warnings_->item(i)->setIcon(style()->standardIcon(QStyle::SP_MessageBoxWarning));
    warnings_->setVisible(warnings_->count() > 0);
    if (!job.setups.empty()) selectSetup(0);
    else showOperations(-1);
}

int JobPanel::setupCount() const { return setups_->topLevelItemCount(); }

int JobPanel::selectedSetup() const
{
    QTreeWidgetItem* item = setups_->currentItem();
    return item != nullptr ? setups_->indexOfTopLevelItem(item) : -1;
}

bool JobPanel::selectSetup(int index)
{
    if (index < 0 || index >= setups_->topLevelItemCount()) return false;
    QTreeWidgetItem* item = setups_->topLevelItem(index);
    if (setups_->currentItem() == item) {
        showOperations(index);
        Q_EMIT setupSelected(index);  // re-shows it (e.g. after a new job with the same row)
    } else {
        setups_->setCurrentItem(item);
    }
    setups_->scrollToItem(item);
    return true;
}

void JobPanel::showOperations(int setup)
{
    operations_->clear();
    if (outcome_ == nullptr || setup < 0 || setup >= static_cast<int>(outcome_->job.setups.size())) return;
    const cam::Setup& s = outcome_->job.setups[static_cast<std::size_t>(setup)];
    for (std::size_t i = 0; i < s.operations.size(); ++i) {
        const cam::Operation& op = s.operations[i];
        const double cut = op.path.length(cam::MoveKind::Cut) + op.path.length(cam::MoveKind::Ramp);
        auto* item = new QTreeWidgetItem(operations_, {qs(op.name), QStringLiteral("T%1").arg(op.tool.id),
                                                       QStringLiteral("%1").arg(qs(fixed(op.feed, 0))),
                                                       QStringLiteral("%1 m").arg(qs(fixed(cut / 1000.0, 2)))});
        item->setIcon(0, swatchIcon(operationColour(i)));
        QString tip = QStringLiteral("<b>%1</b><br>T%2 %3<br>%4 rev/min, feed %5 mm/min, plunge %6 mm/min<br>"
                                     "stepover %7 mm; %8 moves; cut %9 mm, link %10 mm, rapid %11 mm")
                          .arg(qs(op.name).toHtmlEscaped())
                          .arg(op.tool.id)
                          .arg(qs(op.tool.name).toHtmlEscaped(), qs(fixed(op.rpm, 0)), qs(fixed(op.feed, 0)),
                               qs(fixed(op.plungeFeed, 0)), qs(fixed(op.stepover, 2)), qs(count(op.path.moves.size())),
                               qs(fixed(cut, 0)))
                          .arg(qs(fixed(op.path.length(cam::MoveKind::Link), 0)),
                               qs(fixed(op.path.length(cam::MoveKind::Rapid), 0)));
        for (const auto& n : op.notes) tip += QStringLiteral("<br>%1").arg(qs(n).toHtmlEscaped());
        for (int c = 0; c < 4; ++c) item->setToolTip(c, tip);
        item->setTextAlignment(2, Qt::AlignRight | Qt::AlignVCenter);
        item->setTextAlignment(3, Qt::AlignRight | Qt::AlignVCenter);
    }
}

} // namespace fresa::app
