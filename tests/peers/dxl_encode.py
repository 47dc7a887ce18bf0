"""Encodes instruction packets with the ROBOTIS Dynamixel SDK (dynamixel-sdk, pinned) without a
serial port, for byte-for-byte comparison with model-o's encoder.

stdin: ignored (JSON object). stdout: {"packets": {name: [bytes...]}}.
"""
import json
import sys

from dynamixel_sdk import (GroupBulkRead, GroupBulkWrite, GroupSyncRead, GroupSyncWrite,
                           PacketHandler)


class CapturePort:
    """A stand-in PortHandler that records what the SDK writes and never receives anything."""

    def __init__(self):
        self.is_using = False
        self.written = []

    def clearPort(self):
        pass

    def writePort(self, packet):
        self.written.append(list(packet))
        return len(packet)

    def readPort(self, length):
        return []

    def setPacketTimeout(self, length):
        pass

    def setPacketTimeoutMillis(self, ms):
        pass

    def isPacketTimeout(self):
        return True

    def getBaudRate(self):
        return 1000000


def main():
    json.load(sys.stdin)
    ph = PacketHandler(2.0)
    out = {}

    def capture(name, call):
        port = CapturePort()
        call(port)
        port.is_using = False
        out[name] = port.written[0]

    capture("ping", lambda p: ph.ping(p, 1))
    capture("read4", lambda p: ph.readTx(p, 1, 132, 4))
    capture("write1", lambda p: ph.write1ByteTxOnly(p, 2, 64, 1))
    capture("write2", lambda p: ph.write2ByteTxOnly(p, 3, 84, 800))
    capture("write4", lambda p: ph.write4ByteTxOnly(p, 4, 116, 2048))
    capture("write_header_pattern", lambda p: ph.writeTxOnly(p, 1, 116, 4, [0xFF, 0xFF, 0xFD, 0x00]))
    capture("reg_write", lambda p: ph.regWriteTxOnly(p, 1, 65, 1, [1]))
    capture("action", lambda p: ph.action(p, 254))
    capture("reboot", lambda p: ph.reboot(p, 1))
    capture("clear", lambda p: ph.clearMultiTurn(p, 1))
    capture("factory_reset", lambda p: ph.factoryReset(p, 1, 0x02))

    def sync_read(p, fast):
        g = GroupSyncRead(p, ph, 132, 4)
        for i in (1, 2, 3, 4):
            g.addParam(i)
        if fast:
            g.fastSyncReadTxPacket()
        else:
            g.txPacket()

    capture("sync_read", lambda p: sync_read(p, False))
    capture("fast_sync_read", lambda p: sync_read(p, True))

    def sync_write(p):
        g = GroupSyncWrite(p, ph, 116, 4)
        for i in (1, 2, 3, 4):
            v = 1000 + 100 * i
            g.addParam(i, [v & 0xFF, (v >> 8) & 0xFF, 0, 0])
        g.txPacket()

    capture("sync_write", sync_write)

    def bulk_read(p, fast):
        g = GroupBulkRead(p, ph)
        g.addParam(1, 132, 4)
        g.addParam(2, 70, 1)
        if fast:
            g.fastBulkReadTxPacket()
        else:
            g.txPacket()

    capture("bulk_read", lambda p: bulk_read(p, False))
    capture("fast_bulk_read", lambda p: bulk_read(p, True))

    def bulk_write(p):
        g = GroupBulkWrite(p, ph)
        g.addParam(1, 116, 4, [0x00, 0x08, 0x00, 0x00])
        g.addParam(2, 65, 1, [1])
        g.txPacket()

    capture("bulk_write", bulk_write)
    json.dump({"packets": out}, sys.stdout)


if __name__ == "__main__":
    main()
