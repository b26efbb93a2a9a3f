//! `[media.rab]`'s reception keys: `reception = "ideal" | "board"` and the board
//! model's `board_*` parameters (docs/scenarios.md).

use wallfollow_sim::{BoardParams, RabReception};

use super::ScenarioError;
use super::locate::{Context, FieldPath};
use super::raw::RawRab;
use super::validate::{non_negative, one_of, opt, positive};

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
    let drift = opt(ctx, &p.k("board_emit_drift"), raw.board_emit_drift, d.emit_drift, non_negative)?;
    if drift >= 1.0 {
        return Err(ctx.error(&p.k("board_emit_drift"), format!("must be in [0, 1), got {drift}")));
    }
    let data_bits = match raw.board_data_bits {
        None => d.data_bits,
        Some(b @ (8 | 16 | 24 | 32)) => b as u32,
        Some(b) => {
            return Err(ctx.error(&p.k("board_data_bits"), format!("must be 8, 16, 24 or 32, got {b}")));
        }
    };
    let queue_len = match raw.board_queue_len {
        None => d.queue_len,
        Some(n) if n >= 1 => usize::try_from(n).unwrap_or(usize::MAX),
        Some(n) => {
            return Err(ctx.error(&p.k("board_queue_len"), format!("must be an integer >= 1, got {n}")));
        }
    };
    Ok(RabReception::Board(BoardParams {
        lobe_exponent: opt(
            ctx,
            &p.k("board_lobe_exponent"),
            raw.board_lobe_exponent,
            d.lobe_exponent,
            positive,
        )?,
        emit_period_s: opt(
            ctx,
            &p.k("board_emit_period_s"),
            raw.board_emit_period_s,
            d.emit_period_s,
            non_negative,
        )?,
        emit_drift: drift,
        emit_jitter_s: opt(
            ctx,
            &p.k("board_emit_jitter_s"),
            raw.board_emit_jitter_s,
            d.emit_jitter_s,
            non_negative,
        )?,
        symbol_s: d.symbol_s,
        data_bits,
        queue_len,
    }))
}
