//! The planar kinematics: on chains whose joints all turn about parallel axes, the forward
//! kinematics, the tool Jacobian and their tangents along joint-space directions computed in
//! plane geometry are those of the general 3-D kinematics, in every field they fill, in f64 and
//! in the derivative parts of dual numbers.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use telesync_core::kinematics::{forward_kinematics, lift_kinematics, tool_jacobian, Lift};
use telesync_core::robots::paper_slave;
use telesync_core::scalar::{seeded, Dual, Real};
use telesync_core::{RobotData, RobotModel};

#[path = "common/random_planar.rs"]
mod random_planar;
use random_planar::{link, Link};

/// A random chain with its tool at `tool`, under gravity along −y.
fn chain_of(links: &[Link], tool: Isometry3<f64>) -> RobotModel {
    random_planar::chain_of(links, tool, [0.0, -9.81, 0.0])
}

/// The tool frame in the last body: an offset with a part along z and any rotation.
fn tool_offset() -> impl Strategy<Value = Isometry3<f64>> {
    (
        prop::array::uniform3(-0.2..0.2f64),
        prop::array::uniform3(-3.1..3.1f64),
    )
        .prop_map(|(t, [r, p, y])| {
            Isometry3::from_parts(
                Translation3::new(t[0], t[1], t[2]),
                UnitQuaternion::from_euler_angles(r, p, y),
            )
        })
}

/// A random planar chain of 1-8 links with its tool offset, joint positions q and three
/// joint-space directions.
fn chain_and_directions() -> impl Strategy<Value = (Vec<Link>, Isometry3<f64>, Vec<[f64; 4]>)> {
    (prop::collection::vec(link(), 1..=8), tool_offset()).prop_flat_map(|(links, tool)| {
        let n = links.len();
        let joint = (-3.1..3.1f64, -1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64)
            .prop_map(|(q, a, b, c)| [q, a, b, c]);
        (Just(links), Just(tool), prop::collection::vec(joint, n))
    })
}

/// A kinematic field of [`RobotData`], flattened.
type Field<T> = (&'static str, Vec<T>);

fn flat<T: Real>(v: &[Vector3<T>]) -> Vec<T> {
    v.iter().flat_map(|p| p.iter().copied()).collect()
}

/// The fields [`forward_kinematics`] and [`tool_jacobian`] fill.
fn kinematic_fields<T: Real>(data: &RobotData<T>) -> Vec<Field<T>> {
    vec![
        (
            "sin_cos",
            data.sin_cos.iter().flat_map(|&(s, c)| [s, c]).collect(),
        ),
        (
            "rotation",
            data.rotation
                .iter()
                .flat_map(|r| r.iter().copied())
                .collect(),
        ),
        ("position", flat(&data.position)),
        ("axis", flat(&data.axis)),
        ("com", flat(&data.com)),
        ("link_start", flat(&data.link_start)),
        ("link_end", flat(&data.link_end)),
        (
            "tool_rotation",
            data.tool_rotation.iter().copied().collect(),
        ),
        (
            "tool_position",
            data.tool_position.iter().copied().collect(),
        ),
        ("jacobian", data.jacobian.iter().copied().collect()),
    ]
}

/// The fields [`lift_kinematics`] fills for `parts`, the Jacobian computed from them.
fn lifted_fields<T: Real>(data: &RobotData<T>, parts: Lift) -> Vec<Field<T>> {
    let wanted: &[&str] = match parts {
        Lift::Points => &[
            "sin_cos",
            "position",
            "link_start",
            "link_end",
            "tool_position",
        ],
        Lift::Jacobian => &[
            "sin_cos",
            "position",
            "axis",
            "link_start",
            "link_end",
            "tool_position",
            "jacobian",
        ],
        Lift::Full => &[
            "sin_cos",
            "rotation",
            "position",
            "axis",
            "com",
            "link_start",
            "link_end",
            "tool_rotation",
            "tool_position",
            "jacobian",
        ],
    };
    kinematic_fields(data)
        .into_iter()
        .filter(|(name, _)| wanted.contains(name))
        .collect()
}

/// |a − b| ≤ 1e-12 entry by entry (every field is of order one: metres, unit vectors, sines).
fn assert_close(what: &str, ours: &[f64], theirs: &[f64]) {
    assert_eq!(ours.len(), theirs.len(), "{what}: length");
    for (i, (x, y)) in ours.iter().zip(theirs).enumerate() {
        assert!(
            (x - y).abs() <= 1e-12,
            "{what}[{i}]: planar {x} against general {y}"
        );
    }
}

/// The same fields, f64.
fn assert_same_fields(what: &str, ours: &[Field<f64>], theirs: &[Field<f64>]) {
    assert_eq!(ours.len(), theirs.len());
    for ((name, a), (_, b)) in ours.iter().zip(theirs) {
        assert_close(&format!("{what}: {name}"), a, b);
    }
}

/// The same fields, values and derivative parts.
fn assert_same_dual_fields<const N: usize>(
    what: &str,
    ours: &[Field<Dual<N>>],
    theirs: &[Field<Dual<N>>],
) {
    assert_eq!(ours.len(), theirs.len());
    for ((name, a), (_, b)) in ours.iter().zip(theirs) {
        let values = |x: &[Dual<N>]| x.iter().map(|d| d.re).collect::<Vec<_>>();
        let derivatives = |x: &[Dual<N>]| x.iter().flat_map(|d| d.eps).collect::<Vec<_>>();
        assert_close(&format!("{what}: {name}"), &values(a), &values(b));
        assert_close(
            &format!("{what}: ∂{name}"),
            &derivatives(a),
            &derivatives(b),
        );
    }
}

/// Forward kinematics and the tool Jacobian of `model` at `q`.
fn kinematics<T: Real>(model: &RobotModel, q: &[T]) -> RobotData<T> {
    let mut data = RobotData::new(model);
    forward_kinematics(model, &mut data, q);
    tool_jacobian(model, &mut data);
    data
}

/// The f64 kinematics at q lifted along `directions`, and the tool Jacobian of the lift (the
/// controller's derivative passes).
fn lifted(
    model: &RobotModel,
    q: &[f64],
    directions: &[[f64; 4]],
    parts: Lift,
) -> RobotData<Dual<3>> {
    let data = kinematics(model, q);
    let mut out = RobotData::<Dual<3>>::new(model);
    lift_kinematics(model, &data, |k, i| directions[i][k + 1], parts, &mut out);
    if parts != Lift::Points {
        tool_jacobian(model, &mut out);
    }
    out
}

/// The joint positions and the dual numbers seeded with the three directions.
fn positions(joints: &[[f64; 4]]) -> (Vec<f64>, Vec<Dual<3>>) {
    let q = joints.iter().map(|j| j[0]).collect();
    let qd = joints
        .iter()
        .map(|j| seeded(j[0], [j[1], j[2], j[3]]))
        .collect();
    (q, qd)
}

const PARTS: [Lift; 3] = [Lift::Points, Lift::Jacobian, Lift::Full];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Forward kinematics and the tool Jacobian fill every field with the general path's
    /// numbers, in f64 and in dual numbers (values and the three derivative parts).
    #[test]
    fn planar_kinematics_equal_the_general_kinematics(
        (links, tool, joints) in chain_and_directions()
    ) {
        let planar = chain_of(&links, tool);
        prop_assert!(planar.is_planar());
        let general = planar.clone().without_planar_kernel();
        prop_assert!(!general.is_planar());
        let (q, qd) = positions(&joints);

        let ours = kinematics(&planar, &q);
        let theirs = kinematics(&general, &q);
        assert_same_fields("f64", &kinematic_fields(&ours), &kinematic_fields(&theirs));

        let ours = kinematics(&planar, &qd);
        let theirs = kinematics(&general, &qd);
        assert_same_dual_fields("dual", &kinematic_fields(&ours), &kinematic_fields(&theirs));
    }

    /// The lift along joint-space directions fills the fields each [`Lift`] names with the
    /// general lift's numbers, and those are the dual-number forward kinematics' (the exact
    /// tangents), the tool Jacobian on the lift included.
    #[test]
    fn the_planar_lift_equals_the_general_lift_and_the_tangents(
        (links, tool, joints) in chain_and_directions()
    ) {
        let planar = chain_of(&links, tool);
        let general = planar.clone().without_planar_kernel();
        let (q, qd) = positions(&joints);
        let by_dual = kinematics(&planar, &qd);
        for parts in PARTS {
            let ours = lifted_fields(&lifted(&planar, &q, &joints, parts), parts);
            let theirs = lifted_fields(&lifted(&general, &q, &joints, parts), parts);
            assert_same_dual_fields(&format!("{parts:?} lift"), &ours, &theirs);
            let tangents = lifted_fields(&by_dual, parts);
            assert_same_dual_fields(&format!("{parts:?} lift against dual numbers"), &ours, &tangents);
        }
    }
}

/// Every field and every lift of `planar` and of its general twin equal to the last bit (in
/// f64 and dual numbers, values and derivative parts).
fn assert_same_bits(planar: &RobotModel, joints: &[[f64; 4]]) {
    let general = planar.clone().without_planar_kernel();
    let (q, qd) = positions(joints);
    let (ours, theirs) = (kinematics(planar, &q), kinematics(&general, &q));
    for ((name, a), (_, b)) in kinematic_fields(&ours)
        .iter()
        .zip(&kinematic_fields(&theirs))
    {
        assert_eq!(a, b, "f64 {name}");
    }
    let (ours, theirs) = (kinematics(planar, &qd), kinematics(&general, &qd));
    for ((name, a), (_, b)) in kinematic_fields(&ours)
        .iter()
        .zip(&kinematic_fields(&theirs))
    {
        assert_eq!(a, b, "dual {name}");
    }
    for parts in PARTS {
        let ours = lifted_fields(&lifted(planar, &q, joints, parts), parts);
        let theirs = lifted_fields(&lifted(&general, &q, joints, parts), parts);
        for ((name, a), (_, b)) in ours.iter().zip(&theirs) {
            assert_eq!(a, b, "{parts:?} lift: {name}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Where no joint frame is turned (offsets along z, c_z and any tool offset allowed) the
    /// planar path leaves out only exact zeros and ones of the general products, in the same
    /// order: the same numbers to the last bit.
    #[test]
    fn with_unturned_origins_the_planar_kinematics_are_the_general_ones_to_the_bit(
        (mut links, tool, joints) in chain_and_directions()
    ) {
        for link in &mut links {
            link.turn = None;
        }
        assert_same_bits(&chain_of(&links, tool), &joints);
    }
}

/// The paper's slave is such a chain: switching paths changes no run.
#[test]
fn on_the_papers_slave_the_planar_kinematics_are_the_general_ones_to_the_bit() {
    let slave = paper_slave();
    assert!(slave.is_planar());
    let joints = [
        [0.3, 0.5, -0.2, 1.0],
        [-1.4, 0.1, 0.9, -0.3],
        [2.6, -0.7, 0.4, 0.2],
    ];
    assert_same_bits(&slave, &joints);
}
