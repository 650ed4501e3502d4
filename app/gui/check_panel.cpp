// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/check_panel.hpp"
#include "gui/swatch.hpp"

#include "gui/highlight_colors.hpp"
#include "gui/text_format.hpp"

#include <QBrush>
#include <QColor>
#include <QComboBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QIcon>
#include <QLabel>
#include <QPainter>
#include <QPixmap>
#include <QTreeWidget>
#include <QVBoxLayout>

#include "fresa/core/params.hpp"

#include <algorithm>

namespace fresa::app {
namespace {

QColor qcolour(Colour c) { return QColor(c.r, c.g, c.b); }


QString qs(const std::string& s) { return QString::fromStdString(s); }

enum class Severity { Ok, Warning, Bad, Neutral };

QTreeWidgetItem* addRow(QTreeWidgetItem* parent, const QString& name, const QString& value,
                        Severity severity = Severity::Neutral, const QString& tip = {})
{
    auto* item = new QTreeWidgetItem(parent, {name, value});
    if (severity != Severity::Neutral) {
        const Colour c = severity == Severity::Ok ? status::ok : severity == Severity::Warning ? status::warning : status::bad;
        item->setForeground(1, QBrush(qcolour(c)));
        QFont font = item->font(1);
        font.setBold(severity != Severity::Ok);
        item->setFont(1, font);
    }
    if (!tip.isEmpty()) {
        item->setToolTip(0, tip);
        item->setToolTip(1, tip);
    }
    return item;
}

QTreeWidgetItem* addSection(QTreeWidget* tree, const QString& name)
{
    auto* item = new QTreeWidgetItem(tree, {name});
    QFont font = item->font(0);
    font.setBold(true);
    item->setFont(0, font);
    item->setFirstColumnSpanned(true);
    return item;
}

/// A problem row: count, red/orange when non-zero, with the highlight swatch if the view
/// shows this problem.
void addProblem(QTreeWidgetItem* parent, const QString& name, std::size_t n, Severity whenPresent,
                const Colour* highlight, const QString& tip)
{
    auto* item = addRow(parent, name, n == 0 ? QStringLiteral("none") : qs(count(n)),
                        n == 0 ? Severity::Ok : whenPresent, tip);
    if (highlight != nullptr) item->setIcon(0, swatchIcon(*highlight));
}

QString legendHtml()
{
    struct Entry {
        Colour colour;
        const char* text;
    };
    const Entry entries[] = {
        {highlight::boundaryEdge, "boundary edge (hole)"},
        {highlight::nonManifoldEdge, "non-manifold edge"},
        {highlight::inconsistentEdge, "inconsistently oriented edge"},
        {highlight::nonManifoldVertex, "non-manifold vertex"},
        {highlight::degenerateFace, "degenerate face"},
        {highlight::selfIntersection, "self-intersecting face"},
    };
    QString html = QStringLiteral("<b>Highlight colours</b><table cellspacing=2>");
    for (const auto& e : entries) {
        html += QStringLiteral("<tr><td><span style='color:%1; font-size:large'>&#9632;</span></td><td>%2</td></tr>")
                    .arg(qcolour(e.colour).name(), QString::fromLatin1(e.text));
    }
    return html + QStringLiteral("</table>");
}

/// The units offered, in the combo's order.
constexpr core::Unit offeredUnits[] = {core::Unit::Millimetre, core::Unit::Centimetre, core::Unit::Metre,
                                       core::Unit::Inch};

} // namespace

CheckPanel::CheckPanel(QWidget* parent)
    : QWidget(parent), title_(new QLabel(this)), verdict_(new QLabel(this)), tree_(new QTreeWidget(this)),
      legend_(new QLabel(this)), unitsRow_(new QWidget(this)), unitsBox_(new QComboBox(unitsRow_)),
      unitsHint_(new QLabel(this))
{
    auto* layout = new QVBoxLayout(this);
    layout->setContentsMargins(6, 6, 6, 6);
    QFont titleFont = title_->font();
    titleFont.setBold(true);
    titleFont.setPointSizeF(titleFont.pointSizeF() * 1.15);
    title_->setFont(titleFont);
    title_->setTextInteractionFlags(Qt::TextSelectableByMouse);
    verdict_->setWordWrap(true);
    tree_->setColumnCount(2);
    tree_->setHeaderLabels({tr("Property"), tr("Value")});
    tree_->setRootIsDecorated(true);
    tree_->setAlternatingRowColors(true);
    tree_->setUniformRowHeights(true);
    tree_->setSelectionMode(QAbstractItemView::SingleSelection);
    tree_->header()->setSectionResizeMode(0, QHeaderView::ResizeToContents);
    tree_->header()->setStretchLastSection(true);
    legend_->setText(legendHtml());
    legend_->setTextFormat(Qt::RichText);
    layout->addWidget(title_);
    layout->addWidget(verdict_);
    // Units: the file's numbers are read as mm unless the user says otherwise.
    auto* unitsLayout = new QHBoxLayout(unitsRow_);
    unitsLayout->setContentsMargins(0, 0, 0, 0);
    auto* unitsLabel = new QLabel(tr("File units:"), unitsRow_);
    unitsBox_->setObjectName(QStringLiteral("unitsChoice"));
    for (const core::Unit u : offeredUnits)
        unitsBox_->addItem(QString::fromLatin1(core::unitName(u)), static_cast<int>(u));
    unitsBox_->setToolTip(tr("The file does not say its length unit. Pick the one it was made in: the model is "
                             "rescaled to millimetres (1 unit = 1 mm, 10 mm, 1000 mm or 25.4 mm)."));
    unitsLayout->addWidget(unitsLabel);
    unitsLayout->addWidget(unitsBox_);
    unitsLayout->addStretch(1);
    unitsHint_->setWordWrap(true);
    unitsHint_->setObjectName(QStringLiteral("unitsHint"));
    connect(unitsBox_, qOverload<int>(&QComboBox::currentIndexChanged), this, [this](int index) {
        if (settingUnits_ || index < 0) return;
        const auto unit = static_cast<core::Unit>(unitsBox_->itemData(index).toInt());
        if (unit == (chosen_ == core::Unit::Unknown ? core::Unit::Millimetre : chosen_)) return;
        chosen_ = unit;
        Q_EMIT unitsChosen(core::unitToMillimetres(unit), unit);
    });
    layout->addWidget(unitsRow_);
    layout->addWidget(unitsHint_);
    layout->addWidget(tree_, 1);
    layout->addWidget(legend_);
    clear();
}

void CheckPanel::clear()
{
    title_->setText(tr("No model"));
    verdict_->setText(tr("Open a mesh (File > Open, or drop a file on the window) to check it."));
    verdict_->setStyleSheet({});
    tree_->clear();
    resetUnitsChoice();
    reportName_.clear();
    unitsRow_->hide();
    unitsHint_->hide();
}

void CheckPanel::resetUnitsChoice()
{
    chosen_ = core::Unit::Unknown;
    settingUnits_ = true;
    unitsBox_->setCurrentIndex(0);
    settingUnits_ = false;
}

bool CheckPanel::chooseUnit(core::Unit unit)
{
    const int index = unitsBox_->findData(static_cast<int>(unit));
    if (index < 0) return false;
    if (index == unitsBox_->currentIndex() && chosen_ == core::Unit::Unknown && unit == core::Unit::Millimetre) {
        chosen_ = unit;  // "mm" confirmed: the numbers stay as they are
        Q_EMIT unitsChosen(1.0, unit);
        return true;
    }
    unitsBox_->setCurrentIndex(index);  // emits unitsChosen through the combo
    return true;
}

bool CheckPanel::unitsChoiceVisible() const { return !unitsRow_->isHidden(); }

void CheckPanel::showUnitsChoice(const core::CheckReport& r)
{
    const bool offer = !r.units.declared || chosen_ != core::Unit::Unknown;
    unitsRow_->setVisible(offer);
    unitsHint_->setVisible(offer);
    if (!offer) return;
    settingUnits_ = true;
    unitsBox_->setCurrentIndex(
        std::max(0, unitsBox_->findData(static_cast<int>(chosen_ == core::Unit::Unknown ? core::Unit::Millimetre : chosen_))));
    settingUnits_ = false;
    if (chosen_ != core::Unit::Unknown) {
        unitsHint_->setText(tr("<small>Chosen: 1 file unit = %1 mm.</small>")
                                .arg(qs(core::formatNumber(core::unitToMillimetres(chosen_)))));
    } else if (r.units.unit != core::Unit::Unknown && r.units.unit != core::Unit::Millimetre) {
        unitsHint_->setText(tr("<small>Read as mm; the size suggests <b>%1</b>. %2</small>")
                                .arg(QString::fromLatin1(core::unitName(r.units.unit)), qs(r.units.reason).toHtmlEscaped()));
    } else {
        unitsHint_->setText(tr("<small>The file does not say its unit; read as mm.</small>"));
    }
}

void CheckPanel::setReport(const QString& name, const core::CheckReport& r, double seconds)
{
    title_->setText(name);
    tree_->clear();
    if (name != reportName_) resetUnitsChoice();
    reportName_ = name;
    showUnitsChoice(r);

    const std::size_t problems = r.boundaryEdgeCount + r.nonManifoldEdgeCount + r.nonManifoldVertexCount +
                                 r.inconsistentEdgeCount + r.degenerateFaceCount +
                                 r.selfIntersectingFaceCount;
    QString verdict;
    Colour colour = status::ok;
    if (r.watertight()) {
        verdict = tr("Watertight: closed, manifold, oriented, no degenerate or self-intersecting faces.");
    } else {
        QStringList what;
        if (!r.closed()) what << tr("open");
        if (!r.manifold()) what << tr("non-manifold");
        if (!r.oriented()) what << tr("inconsistently oriented");
        if (r.degenerateFaceCount > 0) what << tr("degenerate faces");
        if (r.selfIntersectingFaceCount > 0) what << tr("self-intersecting");
        if (what.isEmpty()) what << tr("self-intersections not checked");
        verdict = tr("Not watertight (%1): repair before milling.").arg(what.join(QStringLiteral(", ")));
        colour = problems > 0 ? status::bad : status::warning;
    }
    verdict_->setText(verdict);
    verdict_->setStyleSheet(QStringLiteral("QLabel { color: white; background: %1; border-radius: 4px; padding: 4px; }")
                                .arg(qcolour(colour).name()));

    auto* model = addSection(tree_, tr("Model"));
    addRow(model, tr("Vertices"), qs(count(r.vertices)));
    QString faces = qs(count(r.faces));
    if (r.quads > 0 || r.otherPolygons > 0) {
        faces += tr(" (%1 tri, %2 quad, %3 other)")
                     .arg(qs(count(r.triangles)), qs(count(r.quads)), qs(count(r.otherPolygons)));
    }
    addRow(model, tr("Faces"), faces);
    addRow(model, tr("Edges"), qs(count(r.edges)));
    if (r.bounds.valid()) {
        const core::Vec3 size = r.bounds.size();
        addRow(model, tr("Size X × Y × Z"),
               qs(fixed(size.x(), 1) + " × " + fixed(size.y(), 1) + " × " + fixed(size.z(), 1) + " mm"),
               Severity::Neutral,
               qs("min (" + fixed(r.bounds.min.x(), 3) + ", " + fixed(r.bounds.min.y(), 3) + ", " +
                  fixed(r.bounds.min.z(), 3) + ") mm\nmax (" + fixed(r.bounds.max.x(), 3) + ", " +
                  fixed(r.bounds.max.y(), 3) + ", " + fixed(r.bounds.max.z(), 3) + ") mm"));
        addRow(model, tr("Diagonal"), qs(millimetres(r.diagonal)));
    }
    addRow(model, tr("Surface area"), qs(fixed(r.area, 1) + " mm²"));
    addRow(model, tr("Volume"), r.volume ? qs(fixed(*r.volume, 1) + " mm³") : tr("— (not closed)"),
           r.volume ? Severity::Neutral : Severity::Warning);
    // A guessed unit is shown as a guess: the file did not say, and the user may need to.
    const QString unitText = chosen_ != core::Unit::Unknown
                                 ? QString::fromLatin1(core::unitName(chosen_)) + tr(" (chosen)")
                             : r.units.unit == core::Unit::Unknown
                                 ? tr("unknown")
                                 : QString::fromLatin1(core::unitName(r.units.unit)) +
                                       (r.units.declared ? QString() : tr(" (guess)"));
    addRow(model, tr("Units"), unitText,
           (r.units.unit == core::Unit::Millimetre && r.units.declared) || chosen_ != core::Unit::Unknown ? Severity::Ok : Severity::Warning,
           qs(r.units.reason));
    addRow(model, tr("Load + check time"), qs(fixed(seconds, 2) + " s"));

    auto* topology = addSection(tree_, tr("Topology"));
    auto* components = addRow(topology, tr("Components"), qs(count(r.components.size())),
                              r.components.size() <= 1 ? Severity::Ok : Severity::Warning,
                              tr("A model for milling is normally one connected piece."));
    // A scan with thousands of specks would make the tree unusable: list the largest.
    constexpr std::size_t listedComponents = 20;
    for (std::size_t i = 0; i < std::min(r.components.size(), listedComponents); ++i) {
        const core::ComponentInfo& c = r.components[i];
        const QString state = c.closed ? tr("closed") : tr("open");
        QString text = c.faces == 1 ? tr("1 face, %1").arg(state) : tr("%1 faces, %2").arg(qs(count(c.faces)), state);
        if (c.genus) text += tr(", genus %1").arg(*c.genus);
        addRow(components, tr("#%1").arg(i + 1), text, c.closed ? Severity::Ok : Severity::Bad);
    }
    if (r.components.size() > listedComponents)
        addRow(components, tr("…"), tr("%1 more").arg(qs(count(r.components.size() - listedComponents))));
    if (r.components.size() == 1 && r.components.front().genus)
        addRow(topology, tr("Genus"), QString::number(*r.components.front().genus), Severity::Neutral,
               tr("Number of handles (through-holes) of the closed surface."));
    addProblem(topology, tr("Isolated vertices"), r.isolatedVertices, Severity::Warning, nullptr,
               tr("Vertices used by no face; harmless, dropped on export."));

    auto* issues = addSection(tree_, tr("Problems"));
    addProblem(issues, tr("Boundary edges"), r.boundaryEdgeCount, Severity::Bad, &highlight::boundaryEdge,
               tr("Edges used by one face only: the surface has holes."));
    addProblem(issues, tr("Non-manifold edges"), r.nonManifoldEdgeCount, Severity::Bad,
               &highlight::nonManifoldEdge, tr("Edges shared by three or more faces."));
    addProblem(issues, tr("Non-manifold vertices"), r.nonManifoldVertexCount, Severity::Bad,
               &highlight::nonManifoldVertex, tr("Vertices whose faces do not form one fan (e.g. two cones touching at a tip)."));
    addProblem(issues, tr("Inconsistent edges"), r.inconsistentEdgeCount, Severity::Bad,
               &highlight::inconsistentEdge, tr("Edges where the two faces are oriented against each other."));
    addProblem(issues, tr("Degenerate faces"), r.degenerateFaceCount, Severity::Warning, &highlight::degenerateFace,
               tr("Faces with zero area or a repeated vertex."));
    addProblem(issues, tr("Duplicate faces"), r.duplicateFaces, Severity::Warning, nullptr,
               tr("Faces with the same vertices as an earlier face."));
    if (r.selfIntersectingPairs) {
        addProblem(issues, tr("Self-intersecting faces"), r.selfIntersectingFaceCount, Severity::Bad,
                   &highlight::selfIntersection,
                   tr("%1 intersecting face pairs.").arg(qs(count(*r.selfIntersectingPairs))));
    } else {
        addRow(issues, tr("Self-intersecting faces"), tr("not checked"), Severity::Warning);
    }
    tree_->expandAll();
    // Long lists of components stay folded: the summary row already says how many.
    if (r.components.size() > 3) components->setExpanded(false);
}

} // namespace fresa::app
