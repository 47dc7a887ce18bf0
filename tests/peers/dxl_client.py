"""Drives model-o's emulated XM430 bus over a pseudo-terminal with the ROBOTIS Dynamixel SDK.

stdin: {"port": "/dev/pts/N", "baud": 1000000, "ids": [1, 2, 3, 4]}.
stdout: JSON with what every call returned (results as SDK COMM_* codes and values).
"""
import json
import sys

from dynamixel_sdk import (COMM_SUCCESS, GroupBulkRead, GroupBulkWrite, GroupSyncRead,
                           GroupSyncWrite, PacketHandler, PortHandler)


def main():
    cfg = json.load(sys.stdin)
    ids = cfg["ids"]
    port = PortHandler(cfg["port"])
    if not port.openPort() or not port.setBaudRate(cfg["baud"]):
        raise SystemExit("cannot open " + cfg["port"])
    ph = PacketHandler(2.0)
    out = {}

    out["ping"] = {str(i): list(ph.ping(port, i)) for i in ids}
    out["ping_missing"] = list(ph.ping(port, 42))
    found, res = ph.broadcastPing(port)
    out["broadcast_ping"] = {"result": res, "found": {str(k): v for k, v in found.items()}}

    # 1, 2 and 4-byte writes and reads.
    out["write1"] = list(ph.write1ByteTxRx(port, ids[0], 65, 1))          # LED
    out["read1"] = list(ph.read1ByteTxRx(port, ids[0], 65))
    out["write2"] = list(ph.write2ByteTxRx(port, ids[0], 84, 640))        # Position P Gain
    out["read2"] = list(ph.read2ByteTxRx(port, ids[0], 84))
    out["write4"] = list(ph.write4ByteTxRx(port, ids[0], 112, 123))       # Profile Velocity
    out["read4"] = list(ph.read4ByteTxRx(port, ids[0], 112))
    out["read_model"] = list(ph.read2ByteTxRx(port, ids[0], 0))
    out["write_read_only"] = list(ph.write2ByteTxRx(port, ids[0], 0, 5))  # Access error
    # EEPROM with torque on: Access error.
    ph.write1ByteTxRx(port, ids[1], 64, 1)
    out["eeprom_torque_on"] = list(ph.write1ByteTxRx(port, ids[1], 9, 0))
    ph.write1ByteTxRx(port, ids[1], 64, 0)

    # Sync write of goal positions (torque off: the goals are stored, nothing moves).
    sw = GroupSyncWrite(port, ph, 116, 4)
    for k, i in enumerate(ids):
        v = 1000 + 100 * k
        sw.addParam(i, [v & 0xFF, (v >> 8) & 0xFF, 0, 0])
    out["sync_write"] = sw.txPacket()

    sr = GroupSyncRead(port, ph, 116, 4)
    for i in ids:
        sr.addParam(i)
    out["sync_read"] = {"result": sr.txRxPacket(),
                        "values": {str(i): sr.getData(i, 116, 4) for i in ids}}
    out["fast_sync_read"] = {"result": sr.fastSyncRead(),
                             "values": {str(i): sr.getData(i, 116, 4) for i in ids}}

    bw = GroupBulkWrite(port, ph)
    bw.addParam(ids[0], 65, 1, [0])
    bw.addParam(ids[1], 108, 4, [50, 0, 0, 0])                            # Profile Acceleration
    out["bulk_write"] = bw.txPacket()

    br = GroupBulkRead(port, ph)
    br.addParam(ids[0], 65, 1)
    br.addParam(ids[1], 108, 4)
    br.addParam(ids[2], 0, 2)
    out["bulk_read"] = {"result": br.txRxPacket(),
                        "values": [br.getData(ids[0], 65, 1), br.getData(ids[1], 108, 4),
                                   br.getData(ids[2], 0, 2)]}
    out["fast_bulk_read"] = {"result": br.fastBulkRead(),
                             "values": [br.getData(ids[0], 65, 1), br.getData(ids[1], 108, 4),
                                        br.getData(ids[2], 0, 2)]}
    port.closePort()
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
