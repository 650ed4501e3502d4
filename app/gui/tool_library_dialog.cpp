// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/tool_library_dialog.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/params.hpp"

#include <QCheckBox>
#include <QComboBox>
#include <QDialogButtonBox>
#include <QDoubleSpinBox>
#include <QGridLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QLocale>
#include <QPushButton>
#include <QSpinBox>
#include <QSplitter>
#include <QTableWidget>
#include <QVBoxLayout>

#include <algorithm>
#include <utility>

namespace fresa::app {
namespace {

namespace m = fresa::machine;

enum Column { Use = 0, Rpm, ChipLoad, Stepdown, Stepover, Feed, Columns };

QDoubleSpinBox* lengthBox(QWidget* parent, double max = 500.0)
{
    auto* box = new QDoubleSpinBox(parent);
    box->setLocale(QLocale::c());
    box->setDecimals(3);
    box->setRange(0.0, max);
    box->setSingleStep(0.5);
    box->setSuffix(QStringLiteral(" mm"));
    return box;
}

QString number(double v) { return QString::fromStdString(core::formatNumber(v)); }

} // namespace

ToolLibraryDialog::ToolLibraryDialog(m::ToolLibrary library, std::filesystem::path target, QWidget* parent)
    : QDialog(parent), library_(std::move(library)), target_(std::move(target)), list_(new QListWidget(this)),
      id_(new QSpinBox(this)), name_(new QLineEdit(this)), type_(new QComboBox(this)), diameter_(lengthBox(this, 100)),
      corner_(lengthBox(this, 50)), flute_(lengthBox(this)), overall_(lengthBox(this)), stickout_(lengthBox(this)),
      shank_(lengthBox(this, 100)), holderDiameter_(lengthBox(this)), holderLength_(lengthBox(this)),
      flutes_(new QSpinBox(this)), cutting_(new QTableWidget(static_cast<int>(m::knownMaterials().size()), Columns, this)),
      error_(new QLabel(this))
{
    setWindowTitle(tr("Tool library"));
    setObjectName(QStringLiteral("toolLibraryDialog"));
    list_->setObjectName(QStringLiteral("toolList"));
    id_->setRange(1, 9999);
    id_->setToolTip(tr("Tool number: the T word of the programs"));
    for (m::ToolType t : {m::ToolType::Flat, m::ToolType::Ball, m::ToolType::Bull})
        type_->addItem(QString::fromLatin1(m::toolTypeName(t)));
    flutes_->setRange(1, 8);
    diameter_->setObjectName(QStringLiteral("toolDiameter"));
    corner_->setToolTip(tr("Bull cutters only: flat 0, ball diameter/2 are implied"));
    stickout_->setToolTip(tr("Length out of the collet: the reach of the tool before the holder touches"));
    holderDiameter_->setToolTip(tr("Largest diameter of the collet nut or holder below the spindle"));

    // Two columns of fields: the cutting table below gets the height.
    auto* form = new QGridLayout;
    const std::pair<QString, QWidget*> fields[] = {
        {tr("Number"), id_},           {tr("Name"), name_},
        {tr("Type"), type_},           {tr("Flutes"), flutes_},
        {tr("Diameter"), diameter_},   {tr("Corner radius"), corner_},
        {tr("Flute length"), flute_},  {tr("Overall length"), overall_},
        {tr("Stick-out"), stickout_},  {tr("Shank diameter"), shank_},
        {tr("Holder diameter"), holderDiameter_}, {tr("Holder length"), holderLength_}};
    for (int i = 0; i < 12; ++i) {
        const int row = i / 2, col = (i % 2) * 2;
        auto* label = new QLabel(fields[i].first, this);
        label->setBuddy(fields[i].second);
        form->addWidget(label, row, col);
        form->addWidget(fields[i].second, row, col + 1);
    }
    form->setColumnStretch(1, 1);
    form->setColumnStretch(3, 1);

    cutting_->setObjectName(QStringLiteral("cuttingTable"));
    cutting_->setHorizontalHeaderLabels({tr("Use"), tr("rpm"), tr("Chip load\n(mm/tooth)"), tr("Stepdown\n(mm)"),
                                         tr("Stepover\n(× diameter)"), tr("Feed\n(mm/min)")});
    QStringList materials;
    for (const std::string& mat : m::knownMaterials()) materials << QString::fromStdString(mat);
    cutting_->setVerticalHeaderLabels(materials);
    cutting_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
    cutting_->setToolTip(tr("Cutting data per material; the feed is rpm × flutes × chip load"));

    auto* add = new QPushButton(tr("Add (copy)"), this);
    auto* remove = new QPushButton(tr("Remove"), this);
    auto* listButtons = new QHBoxLayout;
    listButtons->addWidget(add);
    listButtons->addWidget(remove);
    auto* left = new QWidget(this);
    auto* leftLayout = new QVBoxLayout(left);
    leftLayout->setContentsMargins(0, 0, 0, 0);
    leftLayout->addWidget(list_);
    leftLayout->addLayout(listButtons);
    auto* right = new QWidget(this);
    auto* rightLayout = new QVBoxLayout(right);
    rightLayout->setContentsMargins(0, 0, 0, 0);
    rightLayout->addLayout(form);
    rightLayout->addWidget(cutting_, 1);
    auto* split = new QSplitter(this);
    split->addWidget(left);
    split->addWidget(right);
    split->setStretchFactor(1, 3);

    error_->setObjectName(QStringLiteral("toolLibraryError"));
    error_->setWordWrap(true);
    error_->setStyleSheet(QStringLiteral("color: #b00020"));
    error_->hide();
    auto* where = new QLabel(tr("Saved to %1; the Toolpaths workspace and `fresa job --tools` read it.")
                                 .arg(QString::fromStdString(target_.string())),
                             this);
    where->setWordWrap(true);
    auto* buttons = new QDialogButtonBox(QDialogButtonBox::Save | QDialogButtonBox::Cancel, this);
    auto* layout = new QVBoxLayout(this);
    layout->addWidget(split, 1);
    layout->addWidget(error_);
    layout->addWidget(where);
    layout->addWidget(buttons);
    resize(1000, 620);

    connect(list_, &QListWidget::currentRowChanged, this, [this](int row) {
        if (loading_) return;
        storeTool();
        showTool(row);
    });
    connect(add, &QPushButton::clicked, this, &ToolLibraryDialog::addTool);
    connect(remove, &QPushButton::clicked, this, &ToolLibraryDialog::removeTool);
    connect(buttons, &QDialogButtonBox::accepted, this, [this] {
        if (save().isEmpty()) accept();
    });
    connect(buttons, &QDialogButtonBox::rejected, this, &QDialog::reject);
    for (QDoubleSpinBox* b : {diameter_, corner_, flute_, overall_, stickout_, shank_, holderDiameter_, holderLength_})
        connect(b, qOverload<double>(&QDoubleSpinBox::valueChanged), this, &ToolLibraryDialog::updateFeeds);
    connect(flutes_, qOverload<int>(&QSpinBox::valueChanged), this, &ToolLibraryDialog::updateFeeds);
    connect(cutting_, &QTableWidget::itemChanged, this, [this](QTableWidgetItem* item) {
        if (!loading_ && item->column() != Feed) updateFeeds();
    });
    connect(type_, qOverload<int>(&QComboBox::currentIndexChanged), this,
            [this](int) { corner_->setEnabled(type_->currentText() == QLatin1String("bull")); });
    updateList();
    selectTool(library_.tools.empty() ? -1 : 0);
}

int ToolLibraryDialog::toolCount() const { return static_cast<int>(library_.tools.size()); }

void ToolLibraryDialog::updateList()
{
    loading_ = true;
    list_->clear();
    for (const m::Tool& t : library_.tools)
        list_->addItem(QStringLiteral("T%1  %2").arg(t.id).arg(QString::fromStdString(t.name)));
    loading_ = false;
}

bool ToolLibraryDialog::selectTool(int row)
{
    if (row < 0 || row >= toolCount()) return false;
    if (row != current_) storeTool();
    showTool(row);
    return true;
}

void ToolLibraryDialog::showTool(int row)
{
    if (row < 0 || row >= toolCount()) return;
    current_ = row;
    loading_ = true;
    list_->setCurrentRow(row);
    const m::Tool& t = library_.tools[static_cast<std::size_t>(row)];
    id_->setValue(t.id);
    name_->setText(QString::fromStdString(t.name));
    type_->setCurrentText(QString::fromLatin1(m::toolTypeName(t.type)));
    corner_->setEnabled(t.type == m::ToolType::Bull);
    diameter_->setValue(t.diameter);
    corner_->setValue(t.cornerRadius);
    flute_->setValue(t.fluteLength);
    overall_->setValue(t.overallLength);
    stickout_->setValue(t.stickout);
    shank_->setValue(t.shankDiameter);
    flutes_->setValue(t.flutes);
    holderDiameter_->setValue(t.holderDiameter);
    holderLength_->setValue(t.holderLength);
    const auto& materials = m::knownMaterials();
    for (int r = 0; r < static_cast<int>(materials.size()); ++r) {
        const m::CuttingData* d = t.cuttingFor(materials[static_cast<std::size_t>(r)]);
        auto* use = new QTableWidgetItem;
        use->setFlags(Qt::ItemIsUserCheckable | Qt::ItemIsEnabled);
        use->setCheckState(d ? Qt::Checked : Qt::Unchecked);
        cutting_->setItem(r, Use, use);
        const double values[4] = {d ? d->rpm : 0.0, d ? d->chipLoad : 0.0, d ? d->stepdown : 0.0, d ? d->stepover : 0.0};
        for (int c = Rpm; c <= Stepover; ++c)
            cutting_->setItem(r, c, new QTableWidgetItem(d ? number(values[c - Rpm]) : QString()));
        auto* feed = new QTableWidgetItem;
        feed->setFlags(Qt::ItemIsEnabled);
        cutting_->setItem(r, Feed, feed);
    }
    loading_ = false;
    updateFeeds();
}

void ToolLibraryDialog::storeTool()
{
    if (loading_ || current_ < 0 || current_ >= toolCount()) return;
    m::Tool& t = library_.tools[static_cast<std::size_t>(current_)];
    t.id = id_->value();
    t.name = name_->text().trimmed().toStdString();
    const QString type = type_->currentText();
    t.type = type == QLatin1String("ball") ? m::ToolType::Ball : type == QLatin1String("bull") ? m::ToolType::Bull : m::ToolType::Flat;
    t.diameter = diameter_->value();
    t.cornerRadius = t.type == m::ToolType::Flat ? 0.0 : t.type == m::ToolType::Ball ? t.diameter / 2 : corner_->value();
    t.fluteLength = flute_->value();
    t.overallLength = overall_->value();
    t.stickout = stickout_->value();
    t.shankDiameter = shank_->value();
    t.flutes = flutes_->value();
    t.holderDiameter = holderDiameter_->value();
    t.holderLength = holderLength_->value();
    t.cutting.clear();
    const auto& materials = m::knownMaterials();
    for (int r = 0; r < static_cast<int>(materials.size()); ++r) {
        if (cutting_->item(r, Use) == nullptr || cutting_->item(r, Use)->checkState() != Qt::Checked) continue;
        m::CuttingData d;
        double* fields[4] = {&d.rpm, &d.chipLoad, &d.stepdown, &d.stepover};
        for (int c = Rpm; c <= Stepover; ++c) {
            const QTableWidgetItem* item = cutting_->item(r, c);
            const std::string text = item ? item->text().trimmed().toStdString() : std::string();
            try {
                *fields[c - Rpm] = core::parseNumber(text, materials[static_cast<std::size_t>(r)]);
            } catch (const core::Error&) {
                *fields[c - Rpm] = 0.0;  // the loader names it ("must be > 0") on save
            }
        }
        t.cutting.push_back({materials[static_cast<std::size_t>(r)], d});
    }
    loading_ = true;
    if (QListWidgetItem* item = list_->item(current_))
        item->setText(QStringLiteral("T%1  %2").arg(t.id).arg(QString::fromStdString(t.name)));
    loading_ = false;
}

void ToolLibraryDialog::updateFeeds()
{
    if (loading_) return;
    const auto& materials = m::knownMaterials();
    loading_ = true;
    for (int r = 0; r < static_cast<int>(materials.size()); ++r) {
        QTableWidgetItem* feed = cutting_->item(r, Feed);
        if (feed == nullptr) continue;
        const QTableWidgetItem* rpm = cutting_->item(r, Rpm);
        const QTableWidgetItem* chip = cutting_->item(r, ChipLoad);
        const bool used = cutting_->item(r, Use) && cutting_->item(r, Use)->checkState() == Qt::Checked;
        bool ok1 = false, ok2 = false;
        const double v = rpm ? QLocale::c().toDouble(rpm->text().trimmed(), &ok1) : 0.0;
        const double c = chip ? QLocale::c().toDouble(chip->text().trimmed(), &ok2) : 0.0;
        feed->setText(used && ok1 && ok2 ? QString::number(std::lround(v * flutes_->value() * c)) : QString());
    }
    loading_ = false;
}

const m::ToolLibrary& ToolLibraryDialog::library()
{
    storeTool();
    return library_;
}

void ToolLibraryDialog::addTool()
{
    storeTool();
    m::Tool t = current_ >= 0 ? library_.tools[static_cast<std::size_t>(current_)] : m::Tool{};
    int next = 1;
    for (const m::Tool& other : library_.tools) next = std::max(next, other.id + 1);
    t.id = std::min(next, 9999);
    t.name += " (copy)";
    library_.tools.push_back(t);
    updateList();
    showTool(toolCount() - 1);
}

void ToolLibraryDialog::removeTool()
{
    if (current_ < 0 || toolCount() <= 1) return;
    library_.tools.erase(library_.tools.begin() + current_);
    const int row = std::min(current_, toolCount() - 1);
    current_ = -1;
    updateList();
    showTool(row);
}

QString ToolLibraryDialog::save()
{
    storeTool();
    QString error;
    try {
        std::error_code ec;
        std::filesystem::create_directories(target_.parent_path(), ec);
        m::saveToolLibrary(library_, target_);
    } catch (const core::Error& e) {
        error = QString::fromStdString(e.what());
    }
    error_->setText(error);
    error_->setVisible(!error.isEmpty());
    return error;
}

} // namespace fresa::app
