//! The dope sheet: a summary row, then a row per body group that expands to its joints, each with
//! the keys that hold those joints (diamonds; breakdowns as smaller squares). Click, Shift-click
//! and box select; drag the selection to move it in time; Retime scales it about the playhead;
//! Delete, Ctrl+C / Ctrl+V. On the summary row each interval between two keys is coloured by its
//! fill method, and a right-click sets it (or the key's type). Every multi-key edit is one undo
//! step.
//!
//! A cell is a key and a row: on the summary row it is the whole key, on a group or joint row the
//! key's joints in that row ([`KeyPart`]); the document moves, deletes and copies such parts.

use std::collections::{BTreeMap, BTreeSet};

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, StrokeKind, Vec2};

use crate::backend::{BodyGroup, FillMethod};
use crate::command::Command;
use crate::document::{Document, EditCommand, KeyPart};
use crate::timeline::{FrameAxis, LABEL_GUTTER, TimelineState};
use crate::view::View;
use inbetween_core::interp::KeyKind;

const ROW_H: f32 = 16.0;
const KEY_COLOR: Color32 = Color32::from_rgb(255, 196, 64);
const BREAKDOWN_COLOR: Color32 = Color32::from_rgb(120, 200, 255);
const SELECTED_COLOR: Color32 = Color32::WHITE;

const OUTLINE_COLOR: Color32 = Color32::from_rgb(40, 30, 10);

/// A key mark into `mesh`: a diamond (or an upright square) of half-size `s` at `c`.
fn add_mark(mesh: &mut egui::epaint::Mesh, c: Pos2, s: f32, square: bool, color: Color32) {
    let corners = if square {
        [
            c + Vec2::new(-s, -s),
            c + Vec2::new(s, -s),
            c + Vec2::new(s, s),
            c + Vec2::new(-s, s),
        ]
    } else {
        [
            c + Vec2::new(0.0, -s),
            c + Vec2::new(s, 0.0),
            c + Vec2::new(0.0, s),
            c + Vec2::new(-s, 0.0),
        ]
    };
    let base = mesh.vertices.len() as u32;
    for p in corners {
        mesh.colored_vertex(p, color);
    }
    mesh.add_triangle(base, base + 1, base + 2);
    mesh.add_triangle(base, base + 2, base + 3);
}

/// The fill method's colour on the summary row's intervals.
#[must_use]
pub fn method_color(method: FillMethod) -> Color32 {
    match method {
        FillMethod::Pcmrl => Color32::from_rgb(64, 150, 170),
        FillMethod::Cubic => Color32::from_rgb(110, 120, 190),
        FillMethod::Lerp => Color32::from_rgb(150, 110, 170),
        FillMethod::Hold => Color32::from_rgb(150, 130, 80),
    }
}

/// A row of the sheet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Row {
    /// Every joint.
    Summary,
    /// A body group's joints (`None`: joints outside the body).
    Group(Option<BodyGroup>),
    Joint(usize),
}

fn group_name(group: Option<BodyGroup>) -> &'static str {
    match group {
        Some(BodyGroup::SpineHead) => "Spine and head",
        Some(BodyGroup::LeftArm) => "Left arm",
        Some(BodyGroup::RightArm) => "Right arm",
        Some(BodyGroup::LeftLeg) => "Left leg",
        Some(BodyGroup::RightLeg) => "Right leg",
        None => "Other",
    }
}

/// The joints of `row`.
fn row_joints(doc: &Document, row: Row) -> Vec<usize> {
    let n = doc.skeleton().len();
    match row {
        Row::Summary => (0..n).collect(),
        Row::Joint(j) => vec![j],
        Row::Group(g) => (0..n)
            .filter(|&j| doc.anatomy().map_or(g.is_none(), |a| a.group[j] == g))
            .collect(),
    }
}

/// The part of the key at `frame` that `row` shows: `None` when the key holds none of the row's
/// joints; the whole key on the summary row.
fn part_of(doc: &Document, row: Row, frame: usize) -> Option<KeyPart> {
    let meta = doc.keys().meta(frame)?;
    if row == Row::Summary {
        return Some(KeyPart {
            frame,
            joints: None,
        });
    }
    if meta.is_whole() {
        return Some(KeyPart {
            frame,
            joints: Some(row_joints(doc, row)),
        });
    }
    let joints: Vec<usize> = row_joints(doc, row)
        .into_iter()
        .filter(|&j| meta.holds(j))
        .collect();
    (!joints.is_empty()).then_some(KeyPart {
        frame,
        joints: Some(joints),
    })
}

/// The dope sheet's own state.
#[derive(Clone, Debug, Default)]
pub struct DopeSheetState {
    /// Selected cells.
    pub selected: BTreeSet<(usize, Row)>,
    /// Body groups shown with their joints.
    pub expanded: BTreeSet<Option<BodyGroup>>,
    /// The factor Retime scales the selection by.
    pub retime_factor: f32,
    drag: Option<SheetDrag>,
    /// The key marks last drawn, and what they showed.
    marks: Option<(MarksKey, std::sync::Arc<egui::epaint::Mesh>)>,
    /// Where the context menu was opened.
    menu: Option<Pos2>,
}

/// What the key marks show: when it is the same, last frame's marks are drawn again.
#[derive(Clone, Debug, PartialEq)]
struct MarksKey {
    document: u64,
    revision: u64,
    selected: Vec<(usize, Row)>,
    rows: Vec<Row>,
    view: [u32; 5],
    move_delta: i64,
}

#[derive(Clone, Debug)]
enum SheetDrag {
    /// Moving the selection: from this frame.
    Move { from: usize },
    /// A box from this point.
    Box { from: Pos2 },
}

impl DopeSheetState {
    /// Drops the cached key marks (the benchmark of a layout after an edit).
    pub(crate) fn forget_marks(&mut self) {
        self.marks = None;
    }

    /// The selected parts of keys (one per selected cell that is a key).
    #[must_use]
    pub fn parts(&self, doc: &Document) -> Vec<KeyPart> {
        let mut parts: BTreeMap<usize, Option<BTreeSet<usize>>> = BTreeMap::new();
        for &(frame, row) in &self.selected {
            let Some(part) = part_of(doc, row, frame) else {
                continue;
            };
            let entry = parts.entry(frame).or_insert(Some(BTreeSet::new()));
            match (part.joints, entry.as_mut()) {
                (None, _) => *entry = None,
                (Some(js), Some(set)) => set.extend(js),
                (Some(_), None) => {}
            }
        }
        parts
            .into_iter()
            .map(|(frame, joints)| KeyPart {
                frame,
                joints: joints.map(|s| s.into_iter().collect()),
            })
            .collect()
    }
}

fn rows(doc: &Document, state: &DopeSheetState) -> Vec<Row> {
    let mut rows = vec![Row::Summary];
    let mut groups: Vec<Option<BodyGroup>> = BodyGroup::ALL.iter().copied().map(Some).collect();
    groups.push(None);
    for g in groups {
        let joints = row_joints(doc, Row::Group(g));
        if joints.is_empty() {
            continue;
        }
        rows.push(Row::Group(g));
        if state.expanded.contains(&g) {
            rows.extend(joints.into_iter().map(Row::Joint));
        }
    }
    rows
}

/// What the dope sheet does, for the status line.
pub const SHEET_HINT: &str = "Click a key: select · Shift-click: add · drag empty space: box select · drag keys: move · right-click: key type, interval method · Delete · Ctrl+C / Ctrl+V";

/// The dope sheet panel. Returns whether the pointer is over it.
pub fn dope_sheet_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    timeline: &TimelineState,
    state: &mut DopeSheetState,
    commands: &mut Vec<Command>,
) -> bool {
    if state.retime_factor <= 0.0 || !state.retime_factor.is_finite() {
        state.retime_factor = 2.0;
    }
    // Drop selected cells that are no key any more.
    state
        .selected
        .retain(|&(f, row)| part_of(doc, row, f).is_some());
    toolbar_ui(ui, doc, view, state, commands);

    let rows = rows(doc, state);
    // The rows scroll inside the panel: opening a group never makes the panel taller (which
    // would take the height from the viewport). A drag is the sheet's (box select, move), the
    // wheel scrolls.
    egui::ScrollArea::vertical()
        .id_salt("key sheet rows")
        .auto_shrink([false, false])
        .scroll_source(egui::containers::scroll_area::ScrollSource {
            drag: egui::containers::scroll_area::DragScroll::Never,
            ..Default::default()
        })
        .show(ui, |ui| {
            let (sheet, response) = Sheet::allocate(ui, doc, timeline, rows);
            let shift = ui.input(|i| i.modifiers.shift);
            handle_clicks(&sheet, &response, shift, state, commands);
            handle_drags(ui, &sheet, &response, shift, state, commands);
            if let Some(at) = state.menu {
                context_menu(&sheet, &response, at, state, commands);
            }
            paint_sheet(ui, &sheet, view, response.interact_pointer_pos(), state);
            response.hovered()
        })
        .inner
}

/// The line above the sheet: how many keys are selected, Retime and Delete keys.
fn toolbar_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    state: &mut DopeSheetState,
    commands: &mut Vec<Command>,
) {
    let parts = state.parts(doc);
    ui.horizontal(|ui| {
        ui.label(format!("{} selected", parts.len()));
        let label = ui.label("Retime ×");
        ui.add(
            egui::DragValue::new(&mut state.retime_factor)
                .range(0.05..=20.0)
                .speed(0.01)
                .max_decimals(2),
        )
        .labelled_by(label.id);
        if ui
            .add_enabled(!parts.is_empty(), egui::Button::new("Retime"))
            .on_hover_text("Scale the selected keys in time about the playhead")
            .clicked()
        {
            retime(doc, view.playhead(), &parts, state, commands);
        }
        if ui
            .add_enabled(!parts.is_empty(), egui::Button::new("Delete keys"))
            .clicked()
        {
            commands.push(EditCommand::DeleteKeys(parts.clone()).into());
            state.selected.clear();
        }
    });
}

/// Retime: the selected parts scaled about `pivot` by the factor, and the selection with them
/// (a refused retime keeps the selection and says why).
fn retime(
    doc: &Document,
    pivot: usize,
    parts: &[KeyPart],
    state: &mut DopeSheetState,
    commands: &mut Vec<Command>,
) {
    let factor = state.retime_factor;
    match doc.scaled_keys(parts, pivot, factor) {
        Ok(scaled) => {
            let to: BTreeMap<usize, usize> = scaled
                .moves
                .iter()
                .map(|(part, to)| (part.frame, *to))
                .collect();
            state.selected = state
                .selected
                .iter()
                .map(|&(f, row)| (to.get(&f).copied().unwrap_or(f), row))
                .collect();
            commands.push(
                EditCommand::ScaleKeys {
                    parts: parts.to_vec(),
                    pivot,
                    factor,
                }
                .into(),
            );
        }
        Err(e) => commands.push(
            EditCommand::ShowMessage(crate::document::Message {
                is_error: true,
                text: e.to_string(),
            })
            .into(),
        ),
    }
}

/// The sheet's area and what lies where in it: its rows top to bottom, its frames left to right.
struct Sheet<'a> {
    doc: &'a Document,
    rect: Rect,
    rows: Vec<Row>,
    axis: FrameAxis,
}

impl<'a> Sheet<'a> {
    /// The sheet below the toolbar, one `ROW_H` per row.
    fn allocate(
        ui: &mut egui::Ui,
        doc: &'a Document,
        timeline: &TimelineState,
        rows: Vec<Row>,
    ) -> (Self, egui::Response) {
        let height = ROW_H * rows.len() as f32 + 4.0;
        // The full width, as the timeline has: the same frame is at the same x in both, right
        // of the label column of both.
        let (rect, response) = ui.allocate_exact_size(
            Vec2::new(ui.available_width(), height),
            Sense::click_and_drag(),
        );
        response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Grid, true, "Key sheet"));
        let axis = FrameAxis::of(rect, doc.frames(), timeline);
        let sheet = Self {
            doc,
            rect,
            rows,
            axis,
        };
        (sheet, response)
    }

    fn frames(&self) -> usize {
        self.doc.frames()
    }

    fn row_rect(&self, i: usize) -> Rect {
        Rect::from_min_size(
            Pos2::new(self.rect.left(), self.rect.top() + 2.0 + i as f32 * ROW_H),
            Vec2::new(self.rect.width(), ROW_H),
        )
    }

    fn row_at(&self, pos: Pos2) -> Option<Row> {
        let i = ((pos.y - self.rect.top() - 2.0) / ROW_H).floor();
        self.rows.get(i.max(0.0) as usize).copied()
    }

    /// The cell nearest `pos` in its row, when a key's mark is close enough.
    fn cell_at(&self, pos: Pos2) -> Option<(usize, Row)> {
        if pos.x < FrameAxis::frames_rect(self.rect).left() {
            return None;
        }
        let row = self.row_at(pos)?;
        let doc = self.doc;
        doc.keys()
            .key_frames()
            .into_iter()
            .filter(|&f| part_of(doc, row, f).is_some())
            .map(|f| (f, (self.axis.x(f) - pos.x).abs()))
            .filter(|(_, d)| *d <= 7.0_f32.max(self.axis.frame_width() * 0.5))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(f, _)| (f, row))
    }
}

/// Clicks: select, add, expand a group by its label; a right-click opens the menu there.
fn handle_clicks(
    sheet: &Sheet,
    response: &egui::Response,
    shift: bool,
    state: &mut DopeSheetState,
    commands: &mut Vec<Command>,
) {
    if response.clicked()
        && let Some(pos) = response.interact_pointer_pos()
    {
        match sheet.cell_at(pos) {
            Some(cell) if shift => {
                if !state.selected.remove(&cell) {
                    state.selected.insert(cell);
                }
            }
            Some(cell) => {
                state.selected = BTreeSet::from([cell]);
                commands.push(EditCommand::SelectKey(Some(cell.0)).into());
            }
            None => {
                if let Some(Row::Group(g)) = sheet.row_at(pos)
                    && pos.x < sheet.rect.left() + LABEL_GUTTER
                {
                    if !state.expanded.remove(&g) {
                        state.expanded.insert(g);
                    }
                } else if !shift {
                    state.selected.clear();
                }
            }
        }
    }
    if response.secondary_clicked()
        && let Some(pos) = response.interact_pointer_pos()
    {
        state.menu = Some(pos);
    }
}

/// Drags: move the selection (from a key), or a box (from empty space).
fn handle_drags(
    ui: &egui::Ui,
    sheet: &Sheet,
    response: &egui::Response,
    shift: bool,
    state: &mut DopeSheetState,
    commands: &mut Vec<Command>,
) {
    if response.drag_started()
        && let Some(start) = ui.input(|i| i.pointer.press_origin())
    {
        match sheet.cell_at(start) {
            Some(cell) => {
                if !state.selected.contains(&cell) {
                    state.selected = BTreeSet::from([cell]);
                }
                state.drag = Some(SheetDrag::Move { from: cell.0 });
            }
            None => state.drag = Some(SheetDrag::Box { from: start }),
        }
    }
    if response.drag_stopped() {
        match (state.drag.take(), response.interact_pointer_pos()) {
            (Some(SheetDrag::Move { from }), Some(p)) => {
                let delta = sheet.axis.frame_at(p.x) as i64 - from as i64;
                move_selection(sheet, delta, state, commands);
            }
            (Some(SheetDrag::Box { from }), Some(p)) => {
                box_select(sheet, Rect::from_two_pos(from, p), shift, state);
            }
            _ => {}
        }
    }
}

/// A finished move: the selected parts `delta` frames on (kept in the clip), and the selection
/// with them.
fn move_selection(
    sheet: &Sheet,
    delta: i64,
    state: &mut DopeSheetState,
    commands: &mut Vec<Command>,
) {
    let parts = state.parts(sheet.doc);
    if delta == 0 || parts.is_empty() {
        return;
    }
    let last = sheet.frames() as i64 - 1;
    let moves: Vec<(KeyPart, usize)> = parts
        .iter()
        .map(|p| (p.clone(), (p.frame as i64 + delta).clamp(0, last) as usize))
        .collect();
    commands.push(
        EditCommand::RetimeKeys {
            label: "Move keys",
            moves,
        }
        .into(),
    );
    state.selected = state
        .selected
        .iter()
        .map(|&(f, r)| (((f as i64 + delta).clamp(0, last)) as usize, r))
        .collect();
}

/// A finished box: selects the cells in `area` (added to the selection with Shift).
fn box_select(sheet: &Sheet, area: Rect, shift: bool, state: &mut DopeSheetState) {
    if !shift {
        state.selected.clear();
    }
    let doc = sheet.doc;
    for (i, &row) in sheet.rows.iter().enumerate() {
        if !sheet.row_rect(i).intersects(area) {
            continue;
        }
        for f in doc.keys().key_frames() {
            let x = sheet.axis.x(f);
            if (area.left()..=area.right()).contains(&x) && part_of(doc, row, f).is_some() {
                state.selected.insert((f, row));
            }
        }
    }
}

/// The context menu opened at `at`: the type of the key there, the method of the interval.
fn context_menu(
    sheet: &Sheet,
    response: &egui::Response,
    at: Pos2,
    state: &DopeSheetState,
    commands: &mut Vec<Command>,
) {
    let doc = sheet.doc;
    let frame = sheet.axis.frame_at(at.x);
    let key_here = sheet.cell_at(at).map(|(f, _)| f);
    let left_key = doc
        .keys()
        .key_frames()
        .into_iter()
        .take_while(|&f| f <= frame)
        .last();
    let interval = left_key.filter(|&f| f < doc.keys().last_frame());
    response.context_menu(|ui| {
        if let Some(k) = key_here {
            key_kind_menu(ui, doc, k, state, commands);
        }
        if let Some(f) = interval {
            interval_method_menu(ui, doc, f, commands);
        }
    });
}

/// The menu's part for the key at `k`: Key or Breakdown, for the selected keys (or `k` alone
/// when it is not selected).
fn key_kind_menu(
    ui: &mut egui::Ui,
    doc: &Document,
    k: usize,
    state: &DopeSheetState,
    commands: &mut Vec<Command>,
) {
    ui.label(egui::RichText::new(format!("Key at frame {k}")).weak());
    for (kind, label) in [(KeyKind::Key, "Key"), (KeyKind::Breakdown, "Breakdown")] {
        let current = doc.keys().meta(k).map(|m| m.kind) == Some(kind);
        if ui.radio(current, label).clicked() {
            let mut frames: Vec<usize> = state.parts(doc).iter().map(|p| p.frame).collect();
            if !frames.contains(&k) {
                frames = vec![k];
            }
            commands.push(EditCommand::SetKeyKind { frames, kind }.into());
            ui.close();
        }
    }
    ui.separator();
}

/// The menu's part for the interval from the key at `f`: the clip's method or one of its own.
fn interval_method_menu(ui: &mut egui::Ui, doc: &Document, f: usize, commands: &mut Vec<Command>) {
    let next = doc
        .keys()
        .key_frames()
        .into_iter()
        .find(|&g| g > f)
        .unwrap_or(f);
    ui.label(egui::RichText::new(format!("Frames {f}–{next} fill with")).weak());
    let current = doc.keys().meta(f).and_then(|m| m.method_to_next);
    if ui
        .radio(
            current.is_none(),
            format!("The clip's method ({})", doc.interpolator().label()),
        )
        .clicked()
    {
        commands.push(
            EditCommand::SetIntervalMethod {
                frame: f,
                method: None,
            }
            .into(),
        );
        ui.close();
    }
    for method in [
        FillMethod::Pcmrl,
        FillMethod::Cubic,
        FillMethod::Lerp,
        FillMethod::Hold,
    ] {
        let enabled = method != FillMethod::Pcmrl || doc.methods().contains(&method);
        if ui
            .add_enabled(
                enabled,
                egui::RadioButton::new(current == Some(method), method.label()),
            )
            .clicked()
        {
            commands.push(
                EditCommand::SetIntervalMethod {
                    frame: f,
                    method: Some(method),
                }
                .into(),
            );
            ui.close();
        }
    }
}

/// Draws the sheet: the background, the summary row's intervals, the rows with their labels,
/// the key marks, a drag's box and the playhead.
fn paint_sheet(
    ui: &egui::Ui,
    sheet: &Sheet,
    view: &View,
    pointer: Option<Pos2>,
    state: &mut DopeSheetState,
) {
    let labels = ui.painter_at(sheet.rect);
    labels.rect_filled(sheet.rect, 4.0, ui.visuals().extreme_bg_color);
    let painter = labels.with_clip_rect(FrameAxis::frames_rect(sheet.rect));
    paint_rows(ui, &labels, sheet, state);
    paint_intervals(&painter, sheet);
    let move_delta = match (&state.drag, pointer) {
        (Some(SheetDrag::Move { from }), Some(p)) => sheet.axis.frame_at(p.x) as i64 - *from as i64,
        _ => 0,
    };
    let marks = key_marks(sheet, state, move_delta);
    painter.add(egui::Shape::mesh(marks));
    if let (Some(SheetDrag::Box { from }), Some(p)) = (&state.drag, pointer) {
        painter.rect(
            Rect::from_two_pos(*from, p),
            0.0,
            Color32::from_rgba_unmultiplied(120, 180, 255, 30),
            Stroke::new(1.0, Color32::from_rgb(120, 180, 255)),
            StrokeKind::Inside,
        );
    }
    if sheet.axis.in_view(view.playhead()) {
        let x = sheet.axis.x(view.playhead());
        painter.line_segment(
            [
                Pos2::new(x, sheet.rect.top()),
                Pos2::new(x, sheet.rect.bottom()),
            ],
            Stroke::new(2.0, Color32::from_rgb(240, 80, 80)),
        );
    }
}

/// The intervals between keys on the summary row, coloured by their fill method.
fn paint_intervals(painter: &egui::Painter, sheet: &Sheet) {
    let keys = sheet.doc.keys();
    let methods = keys.interval_methods(sheet.doc.interpolator());
    let summary = sheet.row_rect(0);
    for (i, w) in keys.key_frames().windows(2).enumerate() {
        let (a, b) = (sheet.axis.x(w[0]), sheet.axis.x(w[1]));
        let band = Rect::from_x_y_ranges(a..=b, summary.top() + 4.0..=summary.bottom() - 4.0);
        painter.rect_filled(band, 1.0, method_color(methods[i]).gamma_multiply(0.7));
    }
}

/// Each row's stripe (every other row), its label, and its place for accessibility.
fn paint_rows(ui: &egui::Ui, painter: &egui::Painter, sheet: &Sheet, state: &DopeSheetState) {
    let visuals = ui.visuals();
    let doc = sheet.doc;
    for (i, &row) in sheet.rows.iter().enumerate() {
        let r = sheet.row_rect(i);
        if i % 2 == 1 {
            painter.rect_filled(r, 0.0, visuals.faint_bg_color);
        }
        let label = match row {
            Row::Summary => "Summary".to_string(),
            Row::Group(g) => format!(
                "{} {}",
                if state.expanded.contains(&g) {
                    "-"
                } else {
                    "+"
                },
                group_name(g)
            ),
            Row::Joint(j) => format!("      {}", doc.skeleton().joint(j).name),
        };
        painter.with_clip_rect(FrameAxis::labels_rect(r)).text(
            Pos2::new(sheet.rect.left() + 4.0, r.center().y),
            egui::Align2::LEFT_CENTER,
            label,
            egui::FontId::proportional(10.5),
            visuals.text_color().gamma_multiply(0.85),
        );
        ui.interact(r, ui.scope_id().with(("sheet row", i)), Sense::hover())
            .widget_info(|| {
                egui::WidgetInfo::labeled(
                    egui::Role::Row,
                    true,
                    match row {
                        Row::Summary => "Summary row".to_string(),
                        Row::Group(g) => format!("{} row", group_name(g)),
                        Row::Joint(j) => format!("{} row", doc.skeleton().joint(j).name),
                    },
                )
            });
    }
}

/// Every key mark in one mesh (a sheet of 43 joints × 500 keys is 25,000 marks), made again
/// only when what it shows changes: the keys, the selection, the rows, the view, a drag.
fn key_marks(
    sheet: &Sheet,
    state: &mut DopeSheetState,
    move_delta: i64,
) -> std::sync::Arc<egui::epaint::Mesh> {
    let (rect, axis) = (sheet.rect, sheet.axis);
    let marks_key = MarksKey {
        document: sheet.doc.id(),
        revision: sheet.doc.revision(),
        selected: state.selected.iter().copied().collect(),
        rows: sheet.rows.clone(),
        view: [
            rect.left(),
            rect.top(),
            rect.width(),
            axis.first,
            axis.count,
        ]
        .map(f32::to_bits),
        move_delta,
    };
    if let Some((_, marks)) = state.marks.as_ref().filter(|(k, _)| *k == marks_key) {
        return marks.clone();
    }
    let marks = std::sync::Arc::new(build_marks(sheet, &state.selected, move_delta));
    state.marks = Some((marks_key, marks.clone()));
    marks
}

/// A key mark's colour, half-size and shape: keys are diamonds, breakdowns smaller squares
/// (each on a dark outline).
fn mark_style(kind: KeyKind, selected: bool) -> (Color32, f32, bool) {
    let fill = if selected {
        SELECTED_COLOR
    } else if kind == KeyKind::Breakdown {
        BREAKDOWN_COLOR
    } else {
        KEY_COLOR
    };
    let (s, square) = match kind {
        KeyKind::Key => (5.5, false),
        KeyKind::Breakdown => (3.5, true),
    };
    (fill, s, square)
}

/// The key marks of every row, the selected ones `move_delta` frames on.
fn build_marks(
    sheet: &Sheet,
    selected: &BTreeSet<(usize, Row)>,
    move_delta: i64,
) -> egui::epaint::Mesh {
    let doc = sheet.doc;
    let key_frames = doc.keys().key_frames();
    let metas = doc.keys().metas();
    let frames = sheet.frames();
    // Marks closer than their own width overlap: their outlines would only hide each other.
    let closest = key_frames
        .windows(2)
        .map(|w| w[1] - w[0])
        .min()
        .unwrap_or(usize::MAX);
    let outlined = closest as f32 * sheet.axis.frame_width() >= 12.0;
    let mut marks = egui::epaint::Mesh::default();
    let marks_per_key = if outlined { 8 } else { 4 };
    let rows = &sheet.rows;
    marks
        .vertices
        .reserve(rows.len() * key_frames.len() * marks_per_key);
    marks
        .indices
        .reserve(rows.len() * key_frames.len() * marks_per_key * 3 / 2);
    for (i, &row) in rows.iter().enumerate() {
        let r = sheet.row_rect(i);
        let joints = row_joints(doc, row);
        let shows = |k: usize| {
            let meta = &metas[k];
            row == Row::Summary || meta.is_whole() || joints.iter().any(|&j| meta.holds(j))
        };
        for (k, &f) in key_frames.iter().enumerate() {
            if !sheet.axis.in_view(f) || !shows(k) {
                continue;
            }
            let selected = selected.contains(&(f, row));
            let shift_by = if selected { move_delta } else { 0 };
            let x = sheet
                .axis
                .x(((f as i64 + shift_by).clamp(0, frames as i64 - 1)) as usize);
            let c = Pos2::new(x, r.center().y);
            let (fill, s, square) = mark_style(metas[k].kind, selected);
            if outlined {
                add_mark(&mut marks, c, s + 1.2, square, OUTLINE_COLOR);
            }
            add_mark(&mut marks, c, s, square, fill);
        }
    }
    marks
}
