//! Transfer (the paper's central claim): a map learned on a roughly estimated model, run without
//! adaptation on hands built otherwise. [`mismatched_hands`] draws plausible build and wear
//! errors around a model (pulley radii ±15 %, links ±5 mm, bases ±3 mm, springs ×0.5–2, rest
//! angles ±0.3 rad, tip radius ±2 mm, contact angle ±10°, finger-plane azimuths ±3°, series tendon
//! stiffness down to 15 kN/m; per finger, each parameter independently), [`single_factor_hands`]
//! puts one [`Factor`] at a time at its range's ends so a failure is attributable, and
//! [`transfer`] runs maps beside the plant's oracle on each (`dexmanip eval transfer`,
//! `docs/transfer.md`).

mod eval;
mod hands;

pub use eval::{
    LetterSummary, TARGET_LETTER_ERROR, TARGET_OF_ORACLE, TRANSFER_BUDGET, TRANSFER_LETTERS,
    TargetCheck, TransferCase, TransferParams, TransferRow, TransferScore, transfer, transfer_row,
};
pub use hands::{
    AZIMUTH_RANGE, BASE_RANGE, CONTACT_ANGLE_RANGE, Factor, LINK_RANGE, MAX_DRAWS_PER_HAND,
    MismatchedHand, MismatchedHands, PULLEY_RANGE, REST_RANGE, RIGID_TENDON_COMPLIANCE,
    SPRING_RANGE, TENDON_STIFFNESS_MIN, TIP_RADIUS_RANGE, check_grasps_paper_objects,
    mismatched_hands, single_factor_hands,
};
