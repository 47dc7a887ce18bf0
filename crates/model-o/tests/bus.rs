//! The bus client against the in-memory emulator: every instruction, per-servo results, typed
//! errors, and robustness to garbage, echoes and late replies.

use model_o::control_table as ct;
use model_o::emulator::{Emulator, FaultKind, Faults, MemoryTransport};
use model_o::{
    BackupOp, BulkReadEntry, BulkWriteEntry, Bus, Error, ErrorNumber, ResetScope, StatusError,
    SyncWriteEntry,
};

fn bus(ids: &[u8]) -> Bus<MemoryTransport> {
    Bus::new(MemoryTransport::new(Emulator::new(ids)))
}

fn faulted(kind: &str) -> Bus<MemoryTransport> {
    let faults = Faults::parse(&format!("{kind}=1")).unwrap();
    Bus::new(MemoryTransport::new(
        Emulator::new(&[1, 2]).with_faults(faults, 3),
    ))
}

fn status(id: u8, n: ErrorNumber) -> Error {
    Error::Status {
        id,
        error: StatusError::new(false, Some(n)),
    }
}

#[test]
fn reads_and_writes_with_typed_device_errors() {
    let mut b = bus(&[1, 2]);
    assert_eq!(b.read_item(1, &ct::MODEL_NUMBER).unwrap(), 1020);
    b.write_item(1, &ct::POSITION_P_GAIN, 640).unwrap();
    assert_eq!(b.read(1, 84, 2).unwrap(), 640u16.to_le_bytes());
    assert_eq!(b.write(1, 0, &[1, 2]), Err(status(1, ErrorNumber::Access)));
    assert_eq!(b.write(1, 64, &[2]), Err(status(1, ErrorNumber::DataRange)));
    assert_eq!(
        b.write(1, 117, &[0]),
        Err(status(1, ErrorNumber::DataLength))
    );
    b.write_item(1, &ct::MAX_POSITION_LIMIT, 3000).unwrap();
    assert_eq!(
        b.write_item(1, &ct::GOAL_POSITION, 3500),
        Err(status(1, ErrorNumber::DataLimit))
    );
    assert_eq!(b.read(1, 140, 10), Err(status(1, ErrorNumber::Access)));
    assert!(matches!(
        b.read(7, 0, 2),
        Err(Error::Timeout {
            id: 7,
            received: 0,
            ..
        })
    ));
    assert_eq!(
        b.read(253, 0, 2),
        Err(Error::InvalidId {
            id: 253,
            reason: "a servo ID is 0..=252"
        })
    );
    // Checked before sending: nothing goes out.
    let sent = b.stats().sent;
    assert_eq!(
        b.write_item(1, &ct::LED, 2),
        Err(Error::OutOfRange {
            item: "LED",
            value: 2,
            min: 0,
            max: 1
        })
    );
    assert_eq!(
        b.write_item(1, &ct::PRESENT_POSITION, 0),
        Err(Error::ReadOnly {
            item: "Present Position"
        })
    );
    assert_eq!(b.stats().sent, sent);
}

#[test]
fn eeprom_writes_need_torque_known_off() {
    let mut b = bus(&[1]);
    // Torque unknown: the bus reads it first (one extra transaction), finds it off, writes.
    b.write_item(1, &ct::RETURN_DELAY_TIME, 0).unwrap();
    assert_eq!(b.torque_known(1), Some(false));
    b.write_item(1, &ct::TORQUE_ENABLE, 1).unwrap();
    let sent = b.stats().sent;
    assert_eq!(
        b.write_item(1, &ct::OPERATING_MODE, 4),
        Err(Error::TorqueOn {
            id: 1,
            item: "Operating Mode"
        })
    );
    assert_eq!(
        b.sync_write(
            ct::HOMING_OFFSET.address,
            4,
            &[SyncWriteEntry::new(1, [0, 0, 0, 0])]
        ),
        Err(Error::TorqueOn {
            id: 1,
            item: "Homing Offset"
        })
    );
    assert_eq!(
        b.write(model_o::BROADCAST_ID, 9, &[0]),
        Err(Error::TorqueOn {
            id: 254,
            item: "Return Delay Time"
        })
    );
    assert_eq!(b.stats().sent, sent);
    assert_eq!(
        b.transport()
            .emulator()
            .servo(1)
            .unwrap()
            .get(&ct::OPERATING_MODE),
        3
    );
}

#[test]
fn multi_servo_reads_return_one_result_per_servo() {
    let mut b = bus(&[1, 2, 4]);
    for id in [1, 2, 4] {
        b.write_item(id, &ct::GOAL_POSITION, 1000 + i64::from(id))
            .unwrap();
    }
    let r = b.sync_read(116, 4, &[1, 2, 3, 4]).unwrap();
    assert_eq!(r[0].as_deref().unwrap(), 1001i32.to_le_bytes());
    assert!(matches!(r[2], Err(Error::Timeout { id: 3, .. })));
    assert_eq!(r[3].as_deref().unwrap(), 1004i32.to_le_bytes());
    // Fast Sync Read: the reply stops at the missing servo; the blocks before it are kept.
    let r = b.fast_sync_read(116, 4, &[1, 2, 3, 4]).unwrap();
    assert_eq!(r[1].as_deref().unwrap(), 1002i32.to_le_bytes());
    assert!(matches!(r[2], Err(Error::Timeout { id: 3, .. })));
    assert!(matches!(r[3], Err(Error::Timeout { id: 4, .. })));
    let entries = [
        BulkReadEntry {
            id: 1,
            address: 0,
            length: 2,
        },
        BulkReadEntry {
            id: 2,
            address: 116,
            length: 4,
        },
        BulkReadEntry {
            id: 4,
            address: 140,
            length: 10,
        },
    ];
    for r in [
        b.bulk_read(&entries).unwrap(),
        b.fast_bulk_read(&entries).unwrap(),
    ] {
        assert_eq!(r[0].as_deref().unwrap(), 1020u16.to_le_bytes());
        assert_eq!(r[1].as_deref().unwrap(), 1002i32.to_le_bytes());
        assert_eq!(r[2], Err(status(4, ErrorNumber::Access)));
    }
    b.bulk_write(&[
        BulkWriteEntry {
            id: 1,
            address: 65,
            data: vec![1],
        },
        BulkWriteEntry {
            id: 2,
            address: 112,
            data: vec![9, 0, 0, 0],
        },
    ])
    .unwrap();
    let emu = b.transport().emulator();
    assert_eq!(emu.servo(1).unwrap().get(&ct::LED), 1);
    assert_eq!(emu.servo(2).unwrap().get(&ct::PROFILE_VELOCITY), 9);
    let found = b.broadcast_ping().unwrap();
    assert_eq!(found.iter().map(|f| f.id).collect::<Vec<_>>(), [1, 2, 4]);
}

/// What a callback read handed over: each servo's ID and its data or error, in call order.
type Calls = Vec<(u8, Result<Vec<u8>, Error>)>;

fn record(calls: &mut Calls) -> impl FnMut(u8, Result<&[u8], Error>) + '_ {
    |id, r| calls.push((id, r.map(<[u8]>::to_vec)))
}

#[test]
fn callback_reads_hand_over_each_servo_once_and_agree_with_the_vec_forms() {
    let mut b = bus(&[1, 2, 4]);
    for id in [1, 2, 4] {
        b.write_item(id, &ct::GOAL_POSITION, 1000 + i64::from(id))
            .unwrap();
    }
    let ids = [1, 2, 3, 4];
    let entries = ids.map(|id| BulkReadEntry {
        id,
        address: 116,
        length: 4,
    });
    for kind in ["sync", "fast sync", "bulk", "fast bulk"] {
        let mut calls = Calls::new();
        let vec_form = match kind {
            "sync" => {
                b.sync_read_cb(116, 4, &ids, record(&mut calls)).unwrap();
                b.sync_read(116, 4, &ids).unwrap()
            }
            "fast sync" => {
                b.fast_sync_read_cb(116, 4, &ids, record(&mut calls))
                    .unwrap();
                b.fast_sync_read(116, 4, &ids).unwrap()
            }
            "bulk" => {
                b.bulk_read_cb(&entries, record(&mut calls)).unwrap();
                b.bulk_read(&entries).unwrap()
            }
            _ => {
                b.fast_bulk_read_cb(&entries, record(&mut calls)).unwrap();
                b.fast_bulk_read(&entries).unwrap()
            }
        };
        let mut called: Vec<u8> = calls.iter().map(|c| c.0).collect();
        called.sort_unstable();
        assert_eq!(called, ids, "{kind}: each servo exactly once");
        for (k, &id) in ids.iter().enumerate() {
            let r = &calls.iter().find(|c| c.0 == id).unwrap().1;
            // One implementation: the Vec form is the callback's results in request order.
            assert_eq!(r, &vec_form[k], "{kind}, id {id}");
            if id == 3 || (id == 4 && kind.starts_with("fast")) {
                // Absent, or after the absent one in a combined reply.
                assert!(
                    matches!(r, Err(Error::Timeout { id: i, .. }) if *i == id),
                    "{kind}: {r:?}"
                );
            } else {
                assert_eq!(r.as_deref().unwrap(), (1000 + i32::from(id)).to_le_bytes());
            }
        }
    }
    // A malformed request: typed, nothing sent, the callback never called.
    let sent = b.stats().sent;
    let mut calls = Calls::new();
    assert_eq!(
        b.sync_read_cb(116, 4, &[1, 1], record(&mut calls)),
        Err(Error::Malformed {
            instruction: "Sync Read",
            reason: "id 1 appears twice".into()
        })
    );
    assert_eq!(
        b.fast_sync_read_cb(116, 4, &[], record(&mut calls)),
        Err(Error::Malformed {
            instruction: "Fast Sync Read",
            reason: "no servos".into()
        })
    );
    assert_eq!(
        b.fast_bulk_read_cb(&[], record(&mut calls)),
        Err(Error::Malformed {
            instruction: "Fast Bulk Read",
            reason: "no servos".into()
        })
    );
    assert_eq!(
        b.sync_write(116, 4, &[SyncWriteEntry::new(1, [0u8; 2])]),
        Err(Error::Malformed {
            instruction: "Sync Write",
            reason: "id 1 has 2 bytes, expected 4".into()
        })
    );
    assert!(calls.is_empty());
    assert_eq!(b.stats().sent, sent);
    // Typed entries of any byte container write the same bytes.
    let data = 1500i32.to_le_bytes();
    b.sync_write(116, 4, &[SyncWriteEntry::new(1, &data[..])])
        .unwrap();
    b.sync_write(116, 4, &[SyncWriteEntry::new(2, data.to_vec())])
        .unwrap();
    b.bulk_write(&[BulkWriteEntry {
        id: 4,
        address: 116,
        data,
    }])
    .unwrap();
    for id in [1, 2, 4] {
        assert_eq!(b.read_item(id, &ct::GOAL_POSITION).unwrap(), 1500);
    }
}

#[test]
fn the_other_instructions() {
    let mut b = bus(&[1, 2]);
    b.reg_write(1, 65, &[1]).unwrap();
    assert_eq!(b.read_item(1, &ct::REGISTERED_INSTRUCTION).unwrap(), 1);
    b.action(model_o::BROADCAST_ID).unwrap();
    assert_eq!(b.read_item(1, &ct::LED).unwrap(), 1);
    assert_eq!(b.action(1), Err(status(1, ErrorNumber::Instruction)));
    b.control_table_backup(1, BackupOp::Store).unwrap();
    b.write_item(1, &ct::RETURN_DELAY_TIME, 17).unwrap();
    b.control_table_backup(1, BackupOp::Restore).unwrap();
    assert_eq!(b.read_item(1, &ct::RETURN_DELAY_TIME).unwrap(), 250);
    assert_eq!(
        b.control_table_backup(2, BackupOp::Restore),
        Err(status(2, ErrorNumber::ResultFail))
    );
    b.clear_multi_turn(1).unwrap();
    b.write_item(2, &ct::TORQUE_ENABLE, 1).unwrap();
    b.reboot(2).unwrap();
    assert_eq!(b.torque_known(2), Some(false));
    assert_eq!(b.read_item(2, &ct::TORQUE_ENABLE).unwrap(), 0);
    b.factory_reset(2, ResetScope::ExceptId).unwrap();
    assert_eq!(b.ping(2).unwrap().firmware, 45);
    b.factory_reset(2, ResetScope::All).unwrap();
    assert!(matches!(b.ping(2), Err(Error::Timeout { id: 2, .. })));
    assert_eq!(b.ping(1).unwrap().id, 1);
}

#[test]
fn alerts_are_remembered() {
    let mut b = bus(&[1, 2]);
    b.transport_mut()
        .emulator_mut()
        .servo_mut(2)
        .unwrap()
        .trip(ct::hardware_error::OVERLOAD);
    // The data is valid; the alert is recorded for the caller to act on.
    assert_eq!(b.read_item(2, &ct::HARDWARE_ERROR_STATUS).unwrap(), 32);
    assert_eq!(b.alerts().collect::<Vec<_>>(), [2]);
    assert_eq!(
        b.write_item(2, &ct::TORQUE_ENABLE, 1),
        Err(Error::Status {
            id: 2,
            error: StatusError::new(true, Some(ErrorNumber::ResultFail)),
        })
    );
    b.reboot(2).unwrap();
    assert_eq!(b.alerts().count(), 0);
    b.write_item(2, &ct::TORQUE_ENABLE, 1).unwrap();
}

#[test]
fn garbage_echo_and_late_replies_are_survived() {
    for kind in ["garbage", "echo"] {
        let mut b = faulted(kind);
        for _ in 0..20 {
            assert_eq!(b.ping(1).unwrap().model, 1020, "{kind}");
            let r = b.fast_sync_read(132, 4, &[1, 2]).unwrap();
            assert!(r.iter().all(Result::is_ok), "{kind}");
        }
        // 40 transactions and the one resynchronising ping before the first fast read.
        assert_eq!(b.stats().fences, 1);
        assert_eq!(b.transport().emulator().fault_counts().total(), 41);
    }
    // A late reply comes after the next send; it is dropped, not taken for that send's reply.
    let mut b = faulted("delay");
    assert!(matches!(b.ping(1), Err(Error::Timeout { id: 1, .. })));
    b.transport_mut()
        .emulator_mut()
        .servo_mut(1)
        .unwrap()
        .set_item(&ct::FIRMWARE_VERSION, 99);
    // Every reply is late here, so the bus cannot resynchronise: it refuses rather than guess.
    assert_eq!(
        b.read_item(1, &ct::MODEL_NUMBER),
        Err(Error::Unattributed {
            id: 1,
            reason: "a late reply of the same length may still come and the line did not resynchronise"
        })
    );
    assert!(b.stats().ignored > 0);
}

#[test]
fn corrupt_and_partial_replies_are_typed() {
    let mut b = faulted("crc");
    assert!(matches!(b.ping(1), Err(Error::Crc { .. })));
    let mut b = faulted("partial");
    assert!(matches!(b.ping(1), Err(Error::Timeout { id: 1, .. })));
    let mut b = faulted("drop");
    assert!(matches!(
        b.ping(1),
        Err(Error::Timeout {
            id: 1,
            received: 0,
            ..
        })
    ));
    // The ping and the resynchronising request after it were both dropped.
    let counts = b.transport().emulator().fault_counts();
    assert_eq!(counts.of(FaultKind::Drop), 2);
}

/// A transport double that answers each send with the next canned reply (the last one again
/// once they run out).
struct Canned(Vec<Vec<u8>>, usize, usize);

impl model_o::Transport for Canned {
    fn send(&mut self, _packet: &[u8]) -> model_o::Result<()> {
        if self.1 + 1 < self.0.len() {
            self.1 += 1;
        }
        self.2 = 0;
        Ok(())
    }
    fn receive(&mut self, buf: &mut [u8], _deadline: std::time::Instant) -> model_o::Result<usize> {
        let reply = &self.0[self.1];
        let n = (reply.len() - self.2).min(buf.len());
        buf[..n].copy_from_slice(&reply[self.2..self.2 + n]);
        self.2 += n;
        Ok(n)
    }
    fn reply_timeout(&self, _reply_bytes: usize) -> std::time::Duration {
        std::time::Duration::from_millis(1)
    }
}

#[test]
fn reply_length_mismatch_is_typed() {
    // The first send is the bus's resynchronising ping (a fresh bus cannot know what an earlier
    // process left on the line); then every reply carries 2 data bytes.
    let (mut ping, mut raw) = (Vec::new(), Vec::new());
    model_o::packet::encode_status(1, StatusError::OK, &[0xFC, 0x03, 45], &mut ping).unwrap();
    model_o::packet::encode_status(1, StatusError::OK, &[1, 2], &mut raw).unwrap();
    let mut b = Bus::new(Canned(vec![Vec::new(), ping, raw], 0, 0));
    assert_eq!(
        b.read(1, 132, 4),
        Err(Error::ReplyLength {
            id: 1,
            expected: 4,
            found: 2
        })
    );
    let r = b.sync_read(132, 4, &[1]).unwrap();
    assert_eq!(
        r[0],
        Err(Error::ReplyLength {
            id: 1,
            expected: 4,
            found: 2
        })
    );
}

#[test]
fn opening_a_missing_port_is_a_device_error() {
    let err = model_o::SerialTransport::open(
        "/dev/does-not-exist",
        model_o::SerialConfig::new(1_000_000),
    )
    .unwrap_err();
    assert!(
        matches!(
            &err,
            Error::Device { device, source }
                if device == "/dev/does-not-exist" && source.kind() == std::io::ErrorKind::NotFound
        ),
        "{err:?}"
    );
    let io = std::error::Error::source(&err).and_then(|s| s.downcast_ref::<std::io::Error>());
    assert_eq!(
        io.map(std::io::Error::kind),
        Some(std::io::ErrorKind::NotFound)
    );
    assert!(
        err.to_string().starts_with("/dev/does-not-exist: "),
        "{err}"
    );
    assert_eq!(
        model_o::SerialTransport::open("/dev/null", model_o::SerialConfig::new(0)).unwrap_err(),
        Error::InvalidConfig {
            name: "baud rate",
            value: "0".into(),
            reason: "must be positive"
        }
    );
}

#[test]
fn id_changes_are_answered_from_the_new_id_and_duplicates_refused() {
    let mut b = bus(&[1, 2]);
    // A raw write of the ID: the reply comes from the new ID.
    b.write_item(1, &ct::ID, 5).unwrap();
    assert_eq!(b.ping(5).unwrap().id, 5);
    assert_eq!(
        b.change_id(5, 2),
        Err(Error::IdInUse { id: 2, model: 1020 })
    );
    assert!(
        b.transport().emulator().servo(5).is_some(),
        "nothing was written"
    );
    b.change_id(5, 9).unwrap();
    assert_eq!(b.read_item(9, &ct::ID), Ok(9));
    assert_eq!(
        b.change_id(9, 253),
        Err(Error::InvalidId {
            id: 253,
            reason: "a servo ID is 0..=252"
        })
    );
}

#[test]
fn alerts_are_typed_and_scan_counts_unreadable_replies() {
    let mut b = bus(&[1, 2, 3]);
    b.transport_mut()
        .emulator_mut()
        .servo_mut(3)
        .unwrap()
        .trip(ct::hardware_error::OVERLOAD);
    assert_eq!(b.check_alert(3), Ok(()), "no reply seen yet");
    let scan = b.scan().unwrap();
    assert_eq!((scan.found.len(), scan.unreadable), (3, 0));
    assert_eq!(
        b.check_alert(3),
        Err(Error::HardwareAlert {
            id: 3,
            hardware_error: ct::hardware_error::OVERLOAD
        })
    );
    assert_eq!(b.check_alert(2), Ok(()));
    // The last reply of the broadcast ping has a bad CRC: counted, not dropped silently.
    let mut b = Bus::new(MemoryTransport::new(
        Emulator::new(&[1, 2, 3]).with_faults(Faults::parse("crc=1").unwrap(), 0),
    ));
    let scan = b.scan().unwrap();
    assert_eq!((scan.found.len(), scan.unreadable), (2, 1));
    // Cut short (here inside the second reply; the third never comes): the unreadable tail is
    // counted too.
    let mut b = Bus::new(MemoryTransport::new(
        Emulator::new(&[1, 2, 3]).with_faults(Faults::parse("partial=1").unwrap(), 4),
    ));
    let scan = b.scan().unwrap();
    assert_eq!((scan.found.len(), scan.unreadable), (1, 1), "{scan:?}");
}

#[test]
fn a_missing_fast_reply_names_each_servo() {
    let mut b = bus(&[2, 3]);
    let r = b.fast_sync_read(132, 4, &[1, 2]).unwrap();
    assert!(matches!(r[0], Err(Error::Timeout { id: 1, .. })), "{r:?}");
    assert!(matches!(r[1], Err(Error::Timeout { id: 2, .. })), "{r:?}");
}
