//! What the `[controller]` table needs from the rest of a point: a closed loop, the Fourier
//! reconstructor's spectrum, and a corrector that is driven by it.

use super::{CorrectorSpec, PointConfig, ReconKind};
use crate::control::{ControllerKind, LoopMode};
use crate::correct::dm::DmProjection;

impl PointConfig {
    /// The controller's ranges and requirements: `Err((dotted field, why))`.
    pub fn check_controller(&self) -> Result<(), (String, String)> {
        let c = &self.controller;
        if !c.is_fourier() {
            return Ok(());
        }
        let l = &self.loop_;
        c.validate(l.delay_frames, l.gain).map_err(|e| {
            let section = match e.field {
                "delay_frames" | "gain" => "loop",
                _ => "controller",
            };
            (format!("{section}.{}", e.field), e.message)
        })?;
        let kind = "controller.kind".to_string();
        if l.mode != LoopMode::Closed {
            return Err((
                kind,
                "a Fourier controller closes the loop: it needs loop.mode = \"closed\"".into(),
            ));
        }
        let mvm = matches!(
            self.corrector,
            CorrectorSpec::Dm {
                projection: DmProjection::CalibratedMvm,
                ..
            }
        );
        if self.reconstructor.kind != ReconKind::Fourier
            || mvm
            || self.corrector == CorrectorSpec::None
        {
            return Err((
                kind,
                "the Fourier controllers act on the Fourier reconstructor's spectrum: they need \
                 reconstructor.kind = \"fourier\" and a corrector driven by it (\"ideal\" or a DM \
                 other than the calibrated MVM)"
                    .into(),
            ));
        }
        if c.kind != ControllerKind::Leaky && !self.reconstructor.periodic {
            return Err((
                "reconstructor.periodic".into(),
                "OFC and PFC reconstruct the pseudo-open-loop slopes (the whole turbulence), which \
                 keeps its tip and tilt only with the periodic condition: set \
                 reconstructor.periodic = true"
                    .into(),
            ));
        }
        Ok(())
    }
}
