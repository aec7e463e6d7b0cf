//! The prompts that keep work from being lost, shown over whichever view is up: a journal left behind,
//! offered for recovery; unsaved changes, before the survey is replaced or the window closes (the close
//! button too is held until the user answers).

use super::{SurveyCommand, SurveyView, Then, UnsavedAnswer};
use crate::gui::context::Outbox;

impl SurveyView {
    pub(super) fn prompts_ui(&mut self, ctx: &egui::Context, out: &mut Outbox) {
        if ctx.input(|i| i.viewport().close_requested()) && self.doc.dirty && !self.allow_close {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.unsaved_prompt = Some(Then::Quit);
        }
        self.recovery_ui(ctx, out);
        self.unsaved_ui(ctx, out);
    }

    fn recovery_ui(&self, ctx: &egui::Context, out: &mut Outbox) {
        let Some((path, recovered)) = &self.recovery else { return };
        egui::Modal::new(egui::Id::unique("recover")).show(ctx, |ui| {
            ui.heading("Unsaved work from last time");
            match recovered {
                Ok(r) => {
                    ui.label(format!(
                        "{} not saved: {}",
                        crate::words::count(r.edits.len(), "edit was", "edits were"),
                        path.display()
                    ));
                    ui.horizontal(|ui| {
                        if ui.button("Recover").clicked() {
                            out.ask(SurveyCommand::Recover(true));
                        }
                        if ui.button("Discard them").clicked() {
                            out.ask(SurveyCommand::Recover(false));
                        }
                    });
                }
                Err(e) => {
                    ui.label(format!("{e:#}"));
                    if ui.button("Leave it").on_hover_text("The journal stays where it is").clicked() {
                        out.ask(SurveyCommand::Recover(false));
                    }
                }
            }
        });
    }

    fn unsaved_ui(&self, ctx: &egui::Context, out: &mut Outbox) {
        let Some(then) = &self.unsaved_prompt else { return };
        egui::Modal::new(egui::Id::unique("unsaved")).show(ctx, |ui| {
            ui.heading("Save the survey?");
            let what = match then {
                Then::Quit => "before quitting",
                Then::New | Then::Open(_) | Then::ChooseOpen => "before closing it",
            };
            ui.label(format!("{} has unsaved changes: save them {what}?", self.doc.name()));
            ui.horizontal(|ui| {
                for (text, answer) in [
                    ("Save", UnsavedAnswer::Save),
                    ("Don't save", UnsavedAnswer::Discard),
                    ("Cancel", UnsavedAnswer::Cancel),
                ] {
                    if ui.button(text).clicked() {
                        out.ask(SurveyCommand::Unsaved(answer));
                    }
                }
            });
        });
    }
}
