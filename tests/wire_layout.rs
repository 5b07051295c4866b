//! The Rust message structs mirror their `.msg` files field for field.
//!
//! Invariant: for every wire type, the CDR bytes the struct serializes to
//! (RustDDS's serializer) equal the bytes of an independent encoder that
//! walks the `.msg` file's field list in order, looks each field up by name
//! in the struct's JSON form, and writes it with CDR's rules (little endian,
//! natural alignment relative to the body start, `u32` sequence lengths,
//! strings as `u32` length incl. NUL + bytes + NUL). A field out of order,
//! missing, extra or of another width changes the bytes. Samples use odd
//! string lengths and non-empty sequences so that padding is exercised.
//! Exact equality: both sides are integer byte layouts.

use boomsim::wire::schema::{self, FieldDef, Repeat};
use boomsim::wire::*;
use serde_json::Value;

fn align(out: &mut Vec<u8>, n: usize) {
    while !out.len().is_multiple_of(n) {
        out.push(0);
    }
}

fn encode_primitive(base: &str, v: &Value, out: &mut Vec<u8>, ctx: &str) {
    macro_rules! int {
        ($t:ty) => {{
            let x: $t = v
                .as_i64()
                .map(|x| x as $t)
                .or_else(|| v.as_u64().map(|x| x as $t))
                .unwrap_or_else(|| panic!("{ctx}: {v} is not an integer"));
            align(out, std::mem::size_of::<$t>());
            out.extend_from_slice(&x.to_le_bytes());
        }};
    }
    match base {
        "bool" => out.push(u8::from(
            v.as_bool().unwrap_or_else(|| panic!("{ctx}: bool")),
        )),
        "byte" | "uint8" | "char" => int!(u8),
        "int8" => int!(i8),
        "int16" => int!(i16),
        "uint16" => int!(u16),
        "int32" => int!(i32),
        "uint32" => int!(u32),
        "int64" => int!(i64),
        "uint64" => int!(u64),
        "float32" => {
            align(out, 4);
            out.extend_from_slice(&(v.as_f64().unwrap() as f32).to_le_bytes());
        }
        "float64" => {
            let x = v
                .as_f64()
                .unwrap_or_else(|| panic!("{ctx}: {v} is not a number"));
            align(out, 8);
            out.extend_from_slice(&x.to_le_bytes());
        }
        "string" => {
            let s = v
                .as_str()
                .unwrap_or_else(|| panic!("{ctx}: {v} is not a string"));
            align(out, 4);
            out.extend_from_slice(&(s.len() as u32 + 1).to_le_bytes());
            out.extend_from_slice(s.as_bytes());
            out.push(0);
        }
        other => panic!("{ctx}: primitive {other} not handled by the test encoder"),
    }
}

fn encode_one(f: &FieldDef, v: &Value, out: &mut Vec<u8>, ctx: &str) {
    if f.is_primitive() {
        encode_primitive(&f.base_type, v, out, ctx);
    } else {
        encode_by_msg(&f.base_type, v, out);
    }
}

/// Encodes `value` (a struct's JSON form) as the `.msg` file of
/// `type_name` lays it out.
fn encode_by_msg(type_name: &str, value: &Value, out: &mut Vec<u8>) {
    let iface = schema::interface(type_name).unwrap_or_else(|| panic!("no .msg for {type_name}"));
    let fields: Vec<FieldDef> = schema::parse_fields(iface.package, type_name, iface.text)
        .unwrap()
        .into_iter()
        .filter(|f| !f.is_constant)
        .collect();
    let obj = value
        .as_object()
        .unwrap_or_else(|| panic!("{type_name}: not a struct: {value}"));
    let msg_names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
    let mut struct_names: Vec<&str> = obj.keys().map(String::as_str).collect();
    let mut sorted_msg = msg_names.clone();
    sorted_msg.sort();
    struct_names.sort();
    assert_eq!(
        struct_names, sorted_msg,
        "{type_name}: struct fields vs .msg fields"
    );
    for f in &fields {
        let ctx = format!("{type_name}.{}", f.name);
        let v = &obj[&f.name];
        match f.repeat {
            Repeat::Single => encode_one(f, v, out, &ctx),
            Repeat::Sequence | Repeat::BoundedSequence(_) => {
                let items = v
                    .as_array()
                    .unwrap_or_else(|| panic!("{ctx}: not a sequence"));
                align(out, 4);
                out.extend_from_slice(&(items.len() as u32).to_le_bytes());
                for item in items {
                    encode_one(f, item, out, &ctx);
                }
            }
            Repeat::Array(n) => {
                let items = v
                    .as_array()
                    .unwrap_or_else(|| panic!("{ctx}: not an array"));
                assert_eq!(items.len(), n, "{ctx}");
                for item in items {
                    encode_one(f, item, out, &ctx);
                }
            }
        }
    }
}

fn check<T: RosMessage>(msg: &T) {
    let bytes = encode(msg).unwrap();
    assert_eq!(
        &bytes[..4],
        &[0, 1, 0, 0],
        "{}: encapsulation header",
        T::type_name()
    );
    let mut expected = Vec::new();
    encode_by_msg(
        &T::type_name(),
        &serde_json::to_value(msg).unwrap(),
        &mut expected,
    );
    assert_eq!(
        &bytes[4..],
        &expected[..],
        "{}: CDR body vs .msg layout",
        T::type_name()
    );
    let back: T = decode(&bytes).unwrap();
    assert_eq!(&back, msg, "{}: decode(encode(x)) == x", T::type_name());
}

fn header(frame: &str) -> Header {
    Header {
        stamp: Time {
            sec: 7,
            nanosec: 123_456_789,
        },
        frame_id: frame.to_string(),
    }
}

fn pose_stamped(frame: &str, k: f64) -> PoseStamped {
    PoseStamped {
        header: header(frame),
        pose: Pose {
            position: Point {
                x: k,
                y: -k,
                z: 0.5,
            },
            orientation: Quaternion::from_yaw(0.3 * k),
        },
    }
}

#[test]
fn every_wire_struct_has_the_byte_layout_of_its_msg_file() {
    check(&Time {
        sec: -3,
        nanosec: 4,
    });
    check(&header("abc"));
    check(&Float64 { data: -0.25 });
    check(&LengthGoal {
        target_length: 1.25,
        max_speed: 0.0,
    });
    check(&GoalCancel {
        target_length: 0.28,
        max_speed: -0.5,
    });
    check(&Point {
        x: 1.0,
        y: 2.0,
        z: 3.0,
    });
    check(&Quaternion::from_yaw(1.0));
    check(&pose_stamped("boom_base", 1.0).pose);
    check(&pose_stamped("ab", 1.0));
    check(&Vector3 {
        x: 1.0,
        y: -2.0,
        z: 3.5,
    });
    let tf = TransformStamped {
        header: header("boom_base"),
        child_frame_id: "tip".into(),
        transform: Transform {
            translation: Vector3 {
                x: 1.0,
                y: 2.0,
                z: 0.0,
            },
            rotation: Quaternion::from_yaw(-0.5),
        },
    };
    check(&tf.transform);
    check(&tf);
    check(&NavPath {
        header: header("b"),
        poses: vec![
            pose_stamped("a", 1.0),
            pose_stamped("abcd", 2.0),
            pose_stamped("", 3.0),
        ],
    });
    check(&TFMessage {
        transforms: vec![
            tf.clone(),
            TransformStamped {
                child_frame_id: "x".into(),
                ..tf
            },
        ],
    });
    check(&Clock {
        clock: Time {
            sec: 12,
            nanosec: 5,
        },
    });
    check(&JointState {
        header: header("abc"),
        name: vec!["boom_deploy".into(), "x".into()],
        position: vec![1.5, 2.0],
        velocity: vec![0.05],
        effort: vec![-3.0, 4.0, 5.0],
    });
    let marker = Marker {
        header: header("boom_base"),
        ns: "boom".into(),
        id: 7,
        r#type: Marker::LINE_STRIP,
        action: Marker::ADD,
        pose: pose_stamped("a", 0.5).pose,
        scale: Vector3 {
            x: 0.025,
            y: 0.0,
            z: 0.0,
        },
        color: ColorRGBA {
            r: 0.5,
            g: 0.25,
            b: 1.0,
            a: 0.75,
        },
        lifetime: Duration { sec: 1, nanosec: 3 },
        frame_locked: true,
        points: vec![Point {
            x: 1.0,
            y: 2.0,
            z: 3.0,
        }],
        colors: vec![ColorRGBA {
            r: 0.125,
            g: 0.5,
            b: 0.0,
            a: 1.0,
        }],
        texture_resource: "t".into(),
        texture: CompressedImage {
            header: header("cam"),
            format: "png".into(),
            data: vec![1, 2, 3],
        },
        uv_coordinates: vec![UVCoordinate { u: 0.5, v: 0.25 }],
        text: "tip".into(),
        mesh_resource: "m".into(),
        mesh_file: MeshFile {
            filename: "a.stl".into(),
            data: vec![9],
        },
        mesh_use_embedded_materials: true,
    };
    check(&marker);
    check(&DiagnosticArray {
        header: header("x"),
        status: vec![DiagnosticStatus {
            level: DiagnosticStatus::WARN,
            name: "boomsim: simulation".into(),
            message: "slow".into(),
            hardware_id: "b".into(),
            values: vec![KeyValue {
                key: "real_time_factor".into(),
                value: "0.5".into(),
            }],
        }],
    });
    check(&MarkerArray {
        markers: vec![marker.clone(), Marker::default()],
    });
    check(&BoomState {
        header: header("boom"),
        step: 42,
        deployed_length: 3.5,
        applied_speed: 0.1,
        commanded_speed: 0.2,
        phase: BoomState::PHASE_RELEASED,
        x: vec![0.0, 1.0, 2.0],
        y: vec![0.0, -0.1, -0.3],
        theta: vec![0.0, -0.05, -0.1],
        axial_force: vec![1.0, 2.0],
        shear_force: vec![3.0, 4.0],
        bending_moment: vec![5.0, 6.0],
        kinetic_energy: 7.0,
        strain_energy: 8.0,
        gravitational_energy: -9.0,
        energy_change: 0.125,
        gravity_work: -0.25,
        grid_kinetic_work: 0.5,
        grid_strain_work: -0.75,
        grid_gravity_work: 1.5,
        dissipated_energy: 2.5e-3,
        hub_work: 0.375,
        energy_residual: -1e-13,
        reaction_axial_force: 10.0,
        reaction_transverse_force: -11.0,
        reaction_moment: 12.0,
        hub_angle: 1.25,
        hub_rate: -0.5,
        commanded_hub_rate: -0.625,
        newton_iterations: 3,
        newton_residual: 1e-12,
        rejected_commands: 2,
        clamped_commands: 5,
        z: vec![0.0, 0.01, -0.02],
        qw: vec![1.0, 0.5, 0.25],
        qx: vec![0.0, 0.5, -0.25],
        qy: vec![0.0, -0.5, 0.5],
        qz: vec![0.0, 0.5, 0.75],
        lateral_shear_force: vec![13.0, -14.0],
        torsional_moment: vec![0.125, 0.0625],
        lateral_bending_moment: vec![-15.0, 16.0],
        reaction_lateral_force: 17.0,
        reaction_torsional_moment: -18.0,
        reaction_lateral_moment: 19.0,
        numerical_dissipation: 1.5e-4,
    });
}

/// An 84-byte PoseStamped was measured byte-identical to Cyclone DDS's
/// serialization (see shared/design/ros2-and-mcap-facts.md); with an
/// 8-character frame id ours is 84 bytes too.
#[test]
fn pose_stamped_with_short_frame_id_is_84_bytes() {
    let bytes = encode(&pose_stamped("base_lnk", 1.0)).unwrap();
    // Body: stamp 8 + length 4 + "base_lnk\0" 9 = 21, padded to 24 for the
    // doubles, + 7 doubles 56 = 80; plus the 4-byte encapsulation header.
    assert_eq!(bytes.len(), 84);
}

#[test]
fn dds_type_names_follow_the_rmw_mangling() {
    assert_eq!(Float64::dds_type_name(), "std_msgs::msg::dds_::Float64_");
    assert_eq!(
        BoomState::dds_type_name(),
        "boomsim_msgs::msg::dds_::BoomState_"
    );
    assert_eq!(PoseStamped::type_name(), "geometry_msgs/msg/PoseStamped");
}

#[test]
fn decode_refuses_a_non_cdr_encapsulation() {
    let mut bytes = encode(&Float64 { data: 1.0 }).unwrap();
    bytes[1] = 0x07;
    let e = decode::<Float64>(&bytes).unwrap_err().to_string();
    assert!(
        e.contains("std_msgs/msg/Float64") && e.contains("00 07"),
        "{e}"
    );
    assert!(decode::<Float64>(&[0, 1]).is_err());
    assert!(decode::<BoomState>(&[0, 1, 0, 0, 1]).is_err());
}

/// Issue 20: the README's list of `BoomState`'s fields ("holds, in this
/// order") names every field of `msg/msg/BoomState.msg`, in the file's
/// order: the backticked names of that paragraph that are fields, against
/// the `.msg` file read here.
#[test]
fn readme_lists_every_boom_state_field_in_msg_order() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let msg = std::fs::read_to_string(root.join("msg/msg/BoomState.msg")).unwrap();
    let fields: Vec<&str> = msg
        .lines()
        .map(|l| l.split('#').next().unwrap().trim())
        .filter(|l| !l.is_empty() && !l.contains('='))
        .map(|l| l.split_whitespace().nth(1).unwrap())
        .collect();
    assert!(fields.len() > 30, "{fields:?}");
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let start = readme
        .find("`boomsim_msgs/msg/BoomState` holds, in this order:")
        .expect("the README's field list");
    let paragraph = &readme[start..];
    let paragraph = &paragraph[..paragraph.find("\n\n").unwrap()];
    let listed: Vec<&str> = paragraph
        .split('`')
        .skip(1)
        .step_by(2)
        .filter(|name| fields.contains(name))
        .collect();
    assert_eq!(listed, fields, "the README's BoomState list");
}
