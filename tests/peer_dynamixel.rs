//! model-o against the official ROBOTIS Dynamixel SDK (dynamixel-sdk, pinned in
//! tests/peers/requirements.txt): the SDK as a real client of our emulator over a
//! pseudo-terminal, and our encoded instruction packets byte-for-byte equal to the SDK's.

use dexmanip::peers;
use model_o::control_table as ct;
use model_o::emulator::{Emulator, PtyEmulator};
use model_o::instruction::{
    BulkReadEntry, BulkWriteEntry, Instruction, ResetScope, SyncWriteEntry,
};
use model_o::{BROADCAST_ID, packet};
use serde_json::{Value, json};

fn ours(inst: &Instruction, id: u8) -> Vec<u8> {
    let mut out = Vec::new();
    inst.encode(id, &mut out).unwrap();
    out
}

fn bytes(v: &Value) -> Vec<u8> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_u64().unwrap() as u8)
        .collect()
}

#[test]
#[ignore = "needs the peers venv: tests/peers/setup.sh"]
fn our_packets_equal_the_sdks() {
    let out = peers::run_json("dxl_encode.py", &json!({})).unwrap();
    let sdk = &out["packets"];
    let goal = |i: u16| {
        (1000 + 100 * i)
            .to_le_bytes()
            .iter()
            .chain(&[0, 0])
            .copied()
            .collect::<Vec<u8>>()
    };
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("ping", ours(&Instruction::Ping, 1)),
        (
            "read4",
            ours(
                &Instruction::Read {
                    address: 132,
                    length: 4,
                },
                1,
            ),
        ),
        (
            "write1",
            ours(
                &Instruction::Write {
                    address: 64,
                    data: vec![1],
                },
                2,
            ),
        ),
        (
            "write2",
            ours(
                &Instruction::Write {
                    address: 84,
                    data: 800u16.to_le_bytes().to_vec(),
                },
                3,
            ),
        ),
        (
            "write4",
            ours(
                &Instruction::Write {
                    address: 116,
                    data: 2048u32.to_le_bytes().to_vec(),
                },
                4,
            ),
        ),
        (
            "reg_write",
            ours(
                &Instruction::RegWrite {
                    address: 65,
                    data: vec![1],
                },
                1,
            ),
        ),
        ("action", ours(&Instruction::Action, BROADCAST_ID)),
        ("reboot", ours(&Instruction::Reboot, 1)),
        ("clear", ours(&Instruction::ClearMultiTurn, 1)),
        (
            "factory_reset",
            ours(&Instruction::FactoryReset(ResetScope::ExceptIdAndBaud), 1),
        ),
        (
            "sync_read",
            ours(
                &Instruction::SyncRead {
                    address: 132,
                    length: 4,
                    ids: vec![1, 2, 3, 4],
                },
                BROADCAST_ID,
            ),
        ),
        (
            "fast_sync_read",
            ours(
                &Instruction::FastSyncRead {
                    address: 132,
                    length: 4,
                    ids: vec![1, 2, 3, 4],
                },
                BROADCAST_ID,
            ),
        ),
        (
            "sync_write",
            ours(
                &Instruction::SyncWrite {
                    address: 116,
                    length: 4,
                    entries: (1..=4)
                        .map(|i| SyncWriteEntry {
                            id: i as u8,
                            data: goal(i),
                        })
                        .collect(),
                },
                BROADCAST_ID,
            ),
        ),
        (
            "bulk_read",
            ours(
                &Instruction::BulkRead(vec![
                    BulkReadEntry {
                        id: 1,
                        address: 132,
                        length: 4,
                    },
                    BulkReadEntry {
                        id: 2,
                        address: 70,
                        length: 1,
                    },
                ]),
                BROADCAST_ID,
            ),
        ),
        (
            "fast_bulk_read",
            ours(
                &Instruction::FastBulkRead(vec![
                    BulkReadEntry {
                        id: 1,
                        address: 132,
                        length: 4,
                    },
                    BulkReadEntry {
                        id: 2,
                        address: 70,
                        length: 1,
                    },
                ]),
                BROADCAST_ID,
            ),
        ),
        (
            "bulk_write",
            ours(
                &Instruction::BulkWrite(vec![
                    BulkWriteEntry {
                        id: 1,
                        address: 116,
                        data: vec![0, 8, 0, 0],
                    },
                    BulkWriteEntry {
                        id: 2,
                        address: 65,
                        data: vec![1],
                    },
                ]),
                BROADCAST_ID,
            ),
        ),
    ];
    for (name, packet) in &cases {
        assert_eq!(&bytes(&sdk[*name]), packet, "{name}");
    }
    // Where the SDK and we differ: data holding the header pattern FF FF FD. We stuff it
    // (FF FF FD FD, LEN 10) as the protocol requires; the SDK's txPacket drops the result of its
    // own addStuffing and sends it unstuffed (LEN 9) — which is what our unstuffed encoder gives.
    let data = [0xFF, 0xFF, 0xFD, 0x00];
    let stuffed = ours(
        &Instruction::Write {
            address: 116,
            data: data.to_vec(),
        },
        1,
    );
    let mut unstuffed = Vec::new();
    packet::encode_unstuffed(1, 0x03, &[&[116, 0], &data], &mut unstuffed).unwrap();
    let sdk_packet = bytes(&sdk["write_header_pattern"]);
    assert_eq!(sdk_packet, unstuffed);
    assert_ne!(sdk_packet, stuffed);
    assert_eq!((stuffed[5], sdk_packet[5]), (10, 9));
}

#[test]
#[ignore = "needs the peers venv: tests/peers/setup.sh"]
fn the_sdk_drives_our_emulator_over_a_pty() {
    let pty = PtyEmulator::spawn(Emulator::new(&[1, 2, 3, 4])).unwrap();
    let out = peers::run_json(
        "dxl_client.py",
        &json!({"port": pty.path(), "baud": 1_000_000, "ids": [1, 2, 3, 4]}),
    )
    .unwrap();
    let ok = json!([0, 0]);
    for id in 1..=4 {
        assert_eq!(
            out["ping"][id.to_string()],
            json!([1020, 0, 0]),
            "ping {id}"
        );
    }
    assert_eq!(out["ping_missing"][1], json!(-3001)); // COMM_RX_TIMEOUT
    assert_eq!(out["broadcast_ping"]["result"], json!(0));
    for id in 1..=4 {
        assert_eq!(
            out["broadcast_ping"]["found"][id.to_string()],
            json!([1020, 45])
        );
    }
    assert_eq!(out["write1"], ok);
    assert_eq!(out["read1"], json!([1, 0, 0]));
    assert_eq!(out["write2"], ok);
    assert_eq!(out["read2"], json!([640, 0, 0]));
    assert_eq!(out["write4"], ok);
    assert_eq!(out["read4"], json!([123, 0, 0]));
    assert_eq!(out["read_model"], json!([1020, 0, 0]));
    assert_eq!(out["write_read_only"], json!([0, 7])); // Access Error
    assert_eq!(out["eeprom_torque_on"], json!([0, 7]));
    assert_eq!(out["sync_write"], json!(0));
    for key in ["sync_read", "fast_sync_read"] {
        assert_eq!(out[key]["result"], json!(0), "{key}");
        for (k, id) in (1..=4).enumerate() {
            assert_eq!(
                out[key]["values"][id.to_string()],
                json!(1000 + 100 * k),
                "{key} {id}"
            );
        }
    }
    assert_eq!(out["bulk_write"], json!(0));
    for key in ["bulk_read", "fast_bulk_read"] {
        assert_eq!(out[key]["result"], json!(0), "{key}");
        assert_eq!(out[key]["values"], json!([0, 50, 1020]), "{key}");
    }
    let emu = pty.stop();
    assert_eq!(emu.servo(1).unwrap().get(&ct::POSITION_P_GAIN), 640);
    assert_eq!(emu.servo(4).unwrap().get(&ct::GOAL_POSITION), 1300);
}
