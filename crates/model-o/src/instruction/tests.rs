//! Round trips of every instruction and typed validation errors.

use super::*;
use crate::Decoder;
use proptest::prelude::*;

fn round_trip(inst: &Instruction, id: u8) -> Instruction {
    let mut out = Vec::new();
    inst.encode(id, &mut out).unwrap();
    let mut d = Decoder::new();
    d.push(&out);
    let p = d.next_packet().unwrap().unwrap();
    assert_eq!(p.id, id);
    Instruction::parse(&p).unwrap()
}

#[test]
fn every_instruction_round_trips() {
    let all = [
        (Instruction::Ping, 1),
        (Instruction::Ping, BROADCAST_ID),
        (
            Instruction::Read {
                address: 132,
                length: 4,
            },
            2,
        ),
        (
            Instruction::Write {
                address: 116,
                data: vec![0xFF, 0xFF, 0xFD, 0x00],
            },
            3,
        ),
        (
            Instruction::RegWrite {
                address: 65,
                data: vec![1],
            },
            3,
        ),
        (Instruction::Action, BROADCAST_ID),
        (Instruction::FactoryReset(ResetScope::All), 1),
        (Instruction::FactoryReset(ResetScope::ExceptId), 1),
        (Instruction::FactoryReset(ResetScope::ExceptIdAndBaud), 1),
        (Instruction::Reboot, 1),
        (Instruction::ClearMultiTurn, 1),
        (Instruction::ControlTableBackup(BackupOp::Store), 1),
        (Instruction::ControlTableBackup(BackupOp::Restore), 1),
        (
            Instruction::SyncRead {
                address: 132,
                length: 4,
                ids: vec![1, 2, 3],
            },
            BROADCAST_ID,
        ),
        (
            Instruction::FastSyncRead {
                address: 132,
                length: 4,
                ids: vec![4, 1],
            },
            BROADCAST_ID,
        ),
        (
            Instruction::SyncWrite {
                address: 116,
                length: 2,
                entries: vec![
                    SyncWriteEntry {
                        id: 1,
                        data: vec![1, 2],
                    },
                    SyncWriteEntry {
                        id: 2,
                        data: vec![0xFF, 0xFF],
                    },
                ],
            },
            BROADCAST_ID,
        ),
        (
            Instruction::BulkRead(vec![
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
        (
            Instruction::FastBulkRead(vec![BulkReadEntry {
                id: 7,
                address: 0,
                length: 147,
            }]),
            BROADCAST_ID,
        ),
        (
            Instruction::BulkWrite(vec![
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
    ];
    for (inst, id) in &all {
        assert_eq!(&round_trip(inst, *id), inst, "{}", inst.name());
    }
}

#[test]
fn validation_errors_are_typed() {
    let mut out = Vec::new();
    assert_eq!(
        Instruction::SyncRead {
            address: 0,
            length: 1,
            ids: vec![1]
        }
        .encode(1, &mut out),
        Err(Error::InvalidId {
            id: 1,
            reason: "sync and bulk instructions go to the broadcast ID 254"
        })
    );
    assert_eq!(
        Instruction::SyncRead {
            address: 0,
            length: 1,
            ids: vec![]
        }
        .encode(BROADCAST_ID, &mut out),
        Err(Error::Malformed {
            instruction: "Sync Read",
            reason: "no servos".into()
        })
    );
    assert_eq!(
        Instruction::SyncRead {
            address: 0,
            length: 1,
            ids: vec![3, 3]
        }
        .encode(BROADCAST_ID, &mut out),
        Err(Error::Malformed {
            instruction: "Sync Read",
            reason: "id 3 appears twice".into()
        })
    );
    assert_eq!(
        Instruction::FastSyncRead {
            address: 0,
            length: 1,
            ids: vec![253]
        }
        .encode(BROADCAST_ID, &mut out),
        Err(Error::InvalidId {
            id: 253,
            reason: "a servo ID is 0..=252"
        })
    );
    assert_eq!(
        Instruction::SyncWrite {
            address: 116,
            length: 4,
            entries: vec![SyncWriteEntry {
                id: 1,
                data: vec![1]
            }]
        }
        .encode(BROADCAST_ID, &mut out),
        Err(Error::Malformed {
            instruction: "Sync Write",
            reason: "id 1 has 1 bytes, expected 4".into()
        })
    );
    assert!(out.is_empty());
    let bad = Packet {
        id: 1,
        instruction: 0x77,
        params: vec![],
    };
    assert_eq!(
        Instruction::parse(&bad),
        Err(Error::UnknownInstruction { byte: 0x77 })
    );
    let bad = Packet {
        id: 1,
        instruction: code::READ,
        params: vec![1, 2],
    };
    assert_eq!(
        Instruction::parse(&bad),
        Err(Error::Malformed {
            instruction: "Read",
            reason: "2 parameter bytes, expected 4".into()
        })
    );
}

proptest! {
    #[test]
    fn parse_never_panics(inst in any::<u8>(), params in proptest::collection::vec(any::<u8>(), 0..40)) {
        let _ = Instruction::parse(&Packet { id: 1, instruction: inst, params });
    }

    #[test]
    fn write_round_trips(id in 0u8..=252, address in any::<u16>(), data in proptest::collection::vec(any::<u8>(), 1..40)) {
        let inst = Instruction::Write { address, data };
        prop_assert_eq!(round_trip(&inst, id), inst);
    }
}
