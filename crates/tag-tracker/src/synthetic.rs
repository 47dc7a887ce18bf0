//! Synthetic hand scenes for tests, benches and the demo (features `render` and `tracker`): the
//! Model O's finger tags on distal links around an object whose tag is the POM, at random poses
//! of the Table I workspace, and the simulated overhead rigs that film them.

use grasp_frame::GraspFrame;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;

use std::collections::BTreeMap;

use crate::camera::CameraModel;
use crate::error::Result;
use crate::hand::{FingerMarker, HandMarkers};
use crate::render::PlacedTag;
use crate::rig::{Rig, RigCamera, TagSizes};

/// The four-camera rig of the paper's Fig. 6 as simulated here: cameras of `width × height` px
/// with focal length `focal` px and mild distortion, `height_m` above the palm at the corners of
/// a square of half-side `offset_m`, each looking at the point `target_z` above the palm centre.
///
/// # Errors
/// As [`CameraModel::new`].
pub fn overhead_rig(
    width: u32,
    height: u32,
    focal: f64,
    height_m: f64,
    offset_m: f64,
    target_z: f64,
    tags: TagSizes,
) -> Result<Rig> {
    let mut cams = Vec::new();
    let dist = [
        [-0.08, 0.03, 0.0004, -0.0003, -0.004],
        [-0.06, 0.02, -0.0002, 0.0005, 0.0],
        [-0.1, 0.05, 0.0003, 0.0002, -0.01],
        [-0.07, 0.025, -0.0004, -0.0001, 0.0],
    ];
    for (i, (sx, sy)) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
        .into_iter()
        .enumerate()
    {
        let model = CameraModel::new(
            width,
            height,
            [focal, focal * 1.002],
            [
                f64::from(width) / 2.0 - 0.5 + 3.0 * sx,
                f64::from(height) / 2.0 - 0.5 - 2.0 * sy,
            ],
            dist[i],
        )?;
        let eye = Point3::new(sx * offset_m, sy * offset_m, height_m);
        let target = Point3::new(0.0, 0.0, target_z);
        // The camera looks along +z at the target; its y axis points down the image, as near
        // palm −y as the view allows.
        let z = (target - eye).normalize();
        let up_hint = Vector3::new(0.0, -1.0, 0.0);
        let x = up_hint.cross(&z).normalize();
        let y = z.cross(&x);
        let r = Rotation3::from_basis_unchecked(&[x, y, z]);
        let camera_to_palm =
            Isometry3::from_parts(eye.coords.into(), UnitQuaternion::from_rotation_matrix(&r));
        cams.push(RigCamera {
            name: format!("cam{i}"),
            model,
            camera_to_palm,
            intrinsics_file: None,
        });
    }
    Rig::new(cams, tags)
}

/// A synthetic hand-object state and the tags that show it.
#[derive(Debug, Clone, PartialEq)]
pub struct HandScene {
    /// The true contacts p1..p3, palm frame.
    pub contacts: [Point3<f64>; 3],
    /// The true POM, palm frame.
    pub pom: Isometry3<f64>,
    /// The four tags (fingers p1..p3, then the object).
    pub tags: Vec<PlacedTag>,
}

/// Sizes of the finger and object tags, m.
pub const FINGER_TAG_SIZE: f64 = 0.015;
/// The object tag's size, m.
pub const OBJECT_TAG_SIZE: f64 = 0.03;

/// The simulated rig of `docs/tracking.md` and of the accuracy and speed targets: four
/// 1280 × 720 cameras (f = 900 px, mild distortion) 40 cm above the palm at the corners of a
/// 30 cm square, looking at the point 10 cm above its centre ([`overhead_rig`]), knowing the
/// Model O markers' tags ([`HandMarkers::model_o`]: 15 mm on the fingers, 30 mm on the object).
///
/// # Errors
/// None for these constants; the type is [`overhead_rig`]'s.
pub fn model_o_rig() -> Result<Rig> {
    let markers = HandMarkers::model_o();
    let mut sizes = BTreeMap::from([(markers.object().tag, OBJECT_TAG_SIZE)]);
    for f in markers.fingers() {
        sizes.insert(f.tag, FINGER_TAG_SIZE);
    }
    overhead_rig(
        1280,
        720,
        900.0,
        0.40,
        0.15,
        0.10,
        TagSizes::new(None, sizes)?,
    )
}

/// The scene of contacts `contacts`, distal links inclined `link_angles` (rad from vertical,
/// towards the object) and the POM at `pom` (its tag's centre).
#[must_use]
pub fn hand_scene(
    markers: &HandMarkers,
    contacts: [Point3<f64>; 3],
    link_angles: [f64; 3],
    pom: Isometry3<f64>,
) -> HandScene {
    let centroid =
        Point3::from((contacts[0].coords + contacts[1].coords + contacts[2].coords) / 3.0);
    let rotations = std::array::from_fn(|i| {
        let (c, a) = (contacts[i], link_angles[i]);
        let mut outward = c - centroid;
        outward.z = 0.0;
        let outward = outward.try_normalize(1e-9).unwrap_or_else(Vector3::x);
        // Along the link towards the tip: up and inwards; the back of the link faces out and up.
        let y = (Vector3::z() * a.cos() - outward * a.sin()).normalize();
        let z = (outward * a.cos() + Vector3::z() * a.sin()).normalize();
        let x = y.cross(&z);
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z]))
    });
    let tags = hand_tags(markers, &contacts, &rotations, &pom);
    HandScene {
        contacts,
        pom,
        tags,
    }
}

/// A random state of the Table I workspace: a contact triangle of virtual radius 3.5–5.5 cm
/// (Sec. IV-B) about 10 cm above the palm, its centre within ±2 cm, tilted up to 15°; the POM
/// 7.5 cm above the grasp frame (the handwriting task's lever) and its tag tilted up to 20°;
/// distal links 15–55° from vertical.
pub fn random_hand_scene(markers: &HandMarkers, rng: &mut impl Rng) -> HandScene {
    loop {
        let centre = Vector3::new(
            rng.random_range(-0.02..0.02),
            rng.random_range(-0.02..0.02),
            rng.random_range(0.085..0.115),
        );
        let radius = rng.random_range(0.035..0.055);
        let tilt = UnitQuaternion::from_scaled_axis(
            random_axis(rng) * rng.random_range(0.0..15f64.to_radians()),
        );
        // The thumb at +y, the fingers at ∓x, −y (the Model O's bases).
        let angles = [90f64, -30.0, 210.0].map(|a| (a + rng.random_range(-8.0..8.0)).to_radians());
        let contacts = angles.map(|a| {
            let local = Vector3::new(
                radius * a.cos(),
                radius * a.sin(),
                rng.random_range(-0.004..0.004),
            );
            Point3::from(centre + tilt * local)
        });
        let Ok(x) = GraspFrame::from_contacts(contacts[0], contacts[1], contacts[2]) else {
            continue;
        };
        let z = x.z_axis();
        if z.z < 0.5 {
            continue;
        }
        let lever = x.origin() + z * 0.075;
        let tag_rot =
            UnitQuaternion::from_scaled_axis(
                random_axis(rng) * rng.random_range(0.0..20f64.to_radians()),
            ) * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(-3.0..3.0));
        let pom = Isometry3::from_parts(Translation3::from(lever.coords), tag_rot);
        let links = [0; 3].map(|_| rng.random_range(15f64.to_radians()..55f64.to_radians()));
        return hand_scene(markers, contacts, links, pom);
    }
}

fn random_axis(rng: &mut impl Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if let Some(u) = v.try_normalize(1e-3)
            && v.norm() <= 1.0
        {
            return u;
        }
    }
}

/// The four tags that show a hand state: each finger's tag (size [`FINGER_TAG_SIZE`]) with
/// rotation `rotations[i]` (its frame in the palm frame) placed so that its marker → contact
/// offset lands on `contacts[i]`, and the object's tag (size [`OBJECT_TAG_SIZE`]) placed so that
/// its POM is at `pom`.
#[must_use]
pub fn hand_tags(
    markers: &HandMarkers,
    contacts: &[Point3<f64>; 3],
    rotations: &[UnitQuaternion<f64>; 3],
    pom: &Isometry3<f64>,
) -> Vec<PlacedTag> {
    let mut tags = Vec::with_capacity(4);
    for ((m, c), r) in markers.fingers().iter().zip(contacts).zip(rotations) {
        tags.push(PlacedTag {
            id: m.tag,
            size: FINGER_TAG_SIZE,
            pose: tag_pose_for_contact(m, c, *r),
        });
    }
    let obj = markers.object();
    tags.push(PlacedTag {
        id: obj.tag,
        size: OBJECT_TAG_SIZE,
        pose: pom * obj.pom_in_tag.inverse(),
    });
    tags
}

/// A tag's pose with a finger marker's contact: where to place the tag so that its contact is at
/// `contact` with the tag's axes `rotation` (used by the simulation to put tags on links).
fn tag_pose_for_contact(
    marker: &FingerMarker,
    contact: &Point3<f64>,
    rotation: UnitQuaternion<f64>,
) -> Isometry3<f64> {
    let offset = rotation * marker.contact_in_tag.coords;
    Isometry3::from_parts(Translation3::from(contact.coords - offset), rotation)
}
