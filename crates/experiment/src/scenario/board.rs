//! `[media.rab]`'s reception keys: `reception = "ideal" | "board"` and the board
//! model's `board_*` parameters (docs/scenarios.md).

use wallfollow_sim::{BoardParams, RabReception};

use super::ScenarioError;
use super::bounds::{self, b};
use super::locate::{Context, FieldPath};
use super::raw::RawRab;
use super::validate::{check, num, one_of};

type Result<T> = std::result::Result<T, ScenarioError>;

/// The reception model of `[media.rab]` at `p`: the ideal model unless
/// `reception = "board"`; the `board_*` keys need the board model.
pub(super) fn reception(ctx: &Context<'_>, p: &FieldPath, raw: &RawRab) -> Result<RabReception> {
    let board = match raw.reception.as_deref() {
        None => false,
        Some(s) => one_of(ctx, &p.k("reception"), "reception model", s, &["ideal", "board"])? == "board",
    };
    let given = [
        ("board_lobe_exponent", raw.board_lobe_exponent.is_some()),
        ("board_emit_period_s", raw.board_emit_period_s.is_some()),
        ("board_emit_drift", raw.board_emit_drift.is_some()),
        ("board_emit_jitter_s", raw.board_emit_jitter_s.is_some()),
        ("board_data_bits", raw.board_data_bits.is_some()),
        ("board_queue_len", raw.board_queue_len.is_some()),
    ];
    if !board {
        if let Some((k, _)) = given.iter().find(|(_, g)| *g) {
            return Err(ctx.error(&p.k(k), "needs reception = \"board\"".to_string()));
        }
        return Ok(RabReception::Ideal);
    }
    let d = BoardParams::default();
    let drift = num(
        ctx,
        &p.k("board_emit_drift"),
        raw.board_emit_drift,
        d.emit_drift,
        b!("media.rab.board_emit_drift"),
    )?;
    let data_bits = match raw.board_data_bits {
        None => d.data_bits,
        Some(b @ (8 | 16 | 24 | 32)) => b as u32,
        Some(b) => {
            return Err(ctx.error(&p.k("board_data_bits"), format!("must be 8, 16, 24 or 32, got {b}")));
        }
    };
    let queue_len = match raw.board_queue_len {
        None => d.queue_len,
        Some(n) if n >= 1 => {
            check(ctx, &p.k("board_queue_len"), n as f64, b!("media.rab.board_queue_len"))?;
            usize::try_from(n).unwrap_or(usize::MAX)
        }
        Some(n) => {
            return Err(ctx.error(&p.k("board_queue_len"), format!("must be an integer >= 1, got {n}")));
        }
    };
    let pp = p.k("board_emit_period_s");
    let emit_period_s =
        num(ctx, &pp, raw.board_emit_period_s, d.emit_period_s, b!("media.rab.board_emit_period_s"))?;
    if emit_period_s > 0.0 && emit_period_s < bounds::MIN_EMIT_PERIOD_S {
        return Err(ctx.error(
            &pp,
            format!(
                "must be 0 (the control period) or at least {} s (a frame lasts 6-15 ms), got {}",
                bounds::MIN_EMIT_PERIOD_S,
                bounds::fmt_num(emit_period_s)
            ),
        ));
    }
    Ok(RabReception::Board(BoardParams {
        lobe_exponent: num(
            ctx,
            &p.k("board_lobe_exponent"),
            raw.board_lobe_exponent,
            d.lobe_exponent,
            b!("media.rab.board_lobe_exponent"),
        )?,
        emit_period_s,
        emit_drift: drift,
        emit_jitter_s: num(
            ctx,
            &p.k("board_emit_jitter_s"),
            raw.board_emit_jitter_s,
            d.emit_jitter_s,
            b!("media.rab.board_emit_jitter_s"),
        )?,
        symbol_s: d.symbol_s,
        data_bits,
        queue_len,
    }))
}
