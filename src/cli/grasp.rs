//! `dexmanip grasp`: the grasp frame (Eq. 7), T and the virtual radius of three contacts.

use grasp_frame::{ContactTriangle, GraspFrame};
use nalgebra::Point3;
use serde::Serialize;

use super::CliError;

/// Arguments of `dexmanip grasp`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Three contact points p1;p2;p3 in the palm frame, metres: "x,y,z;x,y,z;x,y,z".
    #[arg(long, allow_hyphen_values = true)]
    pub contacts: String,
    /// Print JSON (keys origin, x_axis, y_axis, z_axis, triangle, virtual_radius) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The answer, in metres and the palm frame.
#[derive(Debug, Serialize, PartialEq)]
pub struct GraspReport {
    /// g_o, m.
    pub origin: [f64; 3],
    /// g_x.
    pub x_axis: [f64; 3],
    /// g_y.
    pub y_axis: [f64; 3],
    /// g_z.
    pub z_axis: [f64; 3],
    /// T = [t_12, t_23, t_31], m.
    pub triangle: [f64; 3],
    /// The virtual object radius, m.
    pub virtual_radius: f64,
}

/// Parses `"x,y,z;x,y,z;x,y,z"` into three points.
///
/// # Errors
/// [`CliError::BadInput`] naming the point and coordinate that could not be read.
pub fn parse_contacts(text: &str) -> Result<[Point3<f64>; 3], CliError> {
    let points: Vec<&str> = text.split(';').map(str::trim).collect();
    if points.len() != 3 {
        return Err(CliError::BadInput(format!(
            "--contacts needs three points separated by ';', found {}: {text:?}",
            points.len()
        )));
    }
    let mut out = [Point3::origin(); 3];
    for (i, point) in points.iter().enumerate() {
        let coords: Vec<&str> = point.split(',').map(str::trim).collect();
        if coords.len() != 3 {
            return Err(CliError::BadInput(format!(
                "contact p{} needs three coordinates x,y,z, found {}: {point:?}",
                i + 1,
                coords.len()
            )));
        }
        for (j, c) in coords.iter().enumerate() {
            let value: f64 = c.parse().map_err(|_| {
                CliError::BadInput(format!(
                    "contact p{} coordinate {}: {c:?} is not a number",
                    i + 1,
                    ["x", "y", "z"][j]
                ))
            })?;
            out[i][j] = value;
        }
    }
    Ok(out)
}

/// Computes the report for three contacts.
///
/// # Errors
/// [`CliError::BadInput`] for degenerate or non-finite contacts.
pub fn report(contacts: [Point3<f64>; 3]) -> Result<GraspReport, CliError> {
    let [p1, p2, p3] = contacts;
    let bad = |e: grasp_frame::GraspError| CliError::BadInput(e.to_string());
    let frame = GraspFrame::from_contacts(p1, p2, p3).map_err(bad)?;
    let triangle = ContactTriangle::from_contacts(p1, p2, p3).map_err(bad)?;
    let v = |v: nalgebra::Vector3<f64>| [v.x, v.y, v.z];
    Ok(GraspReport {
        origin: v(frame.origin().coords),
        x_axis: v(frame.x_axis()),
        y_axis: v(frame.y_axis()),
        z_axis: v(frame.z_axis()),
        triangle: triangle.sides(),
        virtual_radius: triangle.virtual_radius(),
    })
}

/// Runs `dexmanip grasp`.
///
/// # Errors
/// [`CliError::BadInput`] for unreadable or degenerate contacts.
pub fn run(args: &Args) -> Result<(), CliError> {
    let r = report(parse_contacts(&args.contacts)?)?;
    if args.json {
        let text = serde_json::to_string_pretty(&r).map_err(|e| CliError::Failed(e.to_string()))?;
        println!("{text}");
    } else {
        let f = |a: [f64; 3]| format!("({:+.6}, {:+.6}, {:+.6})", a[0], a[1], a[2]);
        println!("grasp frame X (palm frame, m)");
        println!("  origin g_o  {}", f(r.origin));
        println!("  axis   g_x  {}", f(r.x_axis));
        println!("  axis   g_y  {}", f(r.y_axis));
        println!("  axis   g_z  {}", f(r.z_axis));
        println!(
            "contact triangle T (m)  t_12 = {:.6}  t_23 = {:.6}  t_31 = {:.6}",
            r.triangle[0], r.triangle[1], r.triangle[2]
        );
        println!(
            "virtual radius  {:.6} m ({:.2} cm)",
            r.virtual_radius,
            r.virtual_radius * 100.0
        );
    }
    Ok(())
}
