"""Framing of the robot's serial protocol: header, CRC-32 and COBS, see ``docs/serial-protocol.md``.

A *packet* is ``type (u8) | seq (u16 LE) | payload | crc32 (u32 LE)``; on the wire it travels
COBS-encoded and followed by one ``0x00`` delimiter.  This module knows nothing of what the
types mean (``hardware.protocol.messages`` does) and does no I/O.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass

from cobs import cobs

__all__ = [
    "DELIMITER",
    "MAX_ENCODED_BYTES",
    "MAX_PAYLOAD_BYTES",
    "Deframer",
    "Frame",
    "FrameError",
    "decode_frame",
    "encode_frame",
]

DELIMITER = b"\x00"
MAX_PAYLOAD_BYTES = 64
_HEADER = struct.Struct("<BH")
_CRC = struct.Struct("<I")
_MIN_PACKET = _HEADER.size + _CRC.size
_MAX_PACKET = _MIN_PACKET + MAX_PAYLOAD_BYTES
# COBS adds one byte per started block of 254 bytes: one byte for any packet this short.
MAX_ENCODED_BYTES = _MAX_PACKET + 1


class FrameError(ValueError):
    """Bytes between two delimiters are not a valid frame (bad COBS, length or CRC)."""


@dataclass(frozen=True)
class Frame:
    """One decoded frame: message ``type`` (0..255), sequence number ``seq`` (0..65535) and the
    raw ``payload`` (at most ``MAX_PAYLOAD_BYTES``)."""

    type: int
    seq: int
    payload: bytes = b""

    def __post_init__(self) -> None:
        if not 0 <= self.type <= 0xFF:
            raise ValueError(f"frame type {self.type} outside 0..255")
        if not 0 <= self.seq <= 0xFFFF:
            raise ValueError(f"frame seq {self.seq} outside 0..65535")
        if len(self.payload) > MAX_PAYLOAD_BYTES:
            raise ValueError(f"payload of {len(self.payload)} bytes exceeds {MAX_PAYLOAD_BYTES}")


def encode_frame(frame: Frame) -> bytes:
    """The wire bytes of ``frame``: COBS(packet) followed by the ``0x00`` delimiter."""
    body = _HEADER.pack(frame.type, frame.seq) + frame.payload
    packet = body + _CRC.pack(zlib.crc32(body))
    return cobs.encode(packet) + DELIMITER


def decode_frame(encoded: bytes) -> Frame:
    """Decode the bytes between two delimiters (delimiter excluded).

    Raises
    ------
    FrameError
        For anything but a canonical COBS encoding of a packet of valid length and CRC.  No other
        exception escapes, whatever the input.
    """
    if not encoded:
        raise FrameError("empty frame")
    if len(encoded) > MAX_ENCODED_BYTES:
        raise FrameError(f"frame of {len(encoded)} bytes exceeds {MAX_ENCODED_BYTES}")
    try:
        packet = cobs.decode(encoded)
    except cobs.DecodeError as err:
        raise FrameError(f"bad COBS: {err}") from None
    # A flipped code byte can yield a non-canonical encoding; insisting on the canonical one makes
    # decoding one-to-one, so every corruption changes the packet and meets the CRC.
    if cobs.encode(packet) != encoded:
        raise FrameError("non-canonical COBS encoding")
    if len(packet) < _MIN_PACKET:
        raise FrameError(f"packet of {len(packet)} bytes is shorter than {_MIN_PACKET}")
    body, (crc,) = packet[: -_CRC.size], _CRC.unpack(packet[-_CRC.size :])
    if zlib.crc32(body) != crc:
        raise FrameError("CRC mismatch")
    type_, seq = _HEADER.unpack(body[: _HEADER.size])
    return Frame(type=type_, seq=seq, payload=bytes(body[_HEADER.size :]))


class Deframer:
    """Splits a byte stream into frames, resynchronising on the next delimiter after garbage.

    ``feed`` yields each complete frame or the :class:`FrameError` that rejected it (so callers
    can count errors); bytes of an over-long run are discarded up to the next delimiter.
    Empty runs (two delimiters in a row) are skipped silently: senders may emit a lone
    delimiter to flush a receiver.
    """

    def __init__(self) -> None:
        self._buffer = bytearray()
        self._overrun = False
        self.frames_ok = 0
        self.frames_bad = 0

    def feed(self, data: bytes) -> Iterator[Frame | FrameError]:
        start = 0
        while True:
            end = data.find(DELIMITER, start)
            if end < 0:
                self._append(data[start:])
                return
            self._append(data[start:end])
            chunk, overrun = bytes(self._buffer), self._overrun
            self._buffer.clear()
            self._overrun = False
            start = end + 1
            if overrun:
                self.frames_bad += 1
                yield FrameError(f"over-long frame (> {MAX_ENCODED_BYTES} bytes) discarded")
            elif chunk:
                try:
                    frame = decode_frame(chunk)
                except FrameError as err:
                    self.frames_bad += 1
                    yield err
                else:
                    self.frames_ok += 1
                    yield frame

    def _append(self, data: bytes) -> None:
        if self._overrun:
            return
        self._buffer += data
        if len(self._buffer) > MAX_ENCODED_BYTES:
            self._buffer.clear()
            self._overrun = True
