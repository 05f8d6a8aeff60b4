"""Serialized (CDR) forms of the loop's messages, for the 1 kHz paths.

rclpy converts every message between Python objects and C structs on publish and take; for the
loop's small fixed-shape messages that conversion costs more than the work (measured with
``benchmarks/pingpong.py --raw``: the echo process 0.24-0.28 -> 0.18-0.19 cores, round trip
p50 -20 %). The nodes therefore publish bytes built from a template made once (only the stamp
and the numbers change per message) and take raw bytes, read here into light views with the
attribute names of the message types, so the validation code reads them as it reads messages.

The bytes are standard XCDR1 little-endian, what rmw_fastrtps writes: ``ros2 topic echo``,
rosbags and every other subscriber see ordinary ``sensor_msgs/JointState``, ``sensor_msgs/Imu``,
``std_msgs/Float64MultiArray`` and ``rosgraph_msgs/Clock``. ``tests/test_cdr.py`` checks every
form against ``rclpy.serialization`` both ways.

Alignment in CDR is relative to the end of the 4-byte encapsulation header.
"""
from __future__ import annotations

import functools
import operator
import struct

from .messages import MessageError

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_ENCAPSULATION = b'\x00\x01\x00\x00'  # CDR, little-endian


class CdrError(MessageError):
    """The bytes are not a message of the expected type (truncated or inconsistent)."""


def _split_ns(stamp_ns: int) -> tuple[int, int]:
    return divmod(int(stamp_ns), 1_000_000_000)


class _Builder:
    """Appends CDR fields to a template and remembers where the variable ones are."""

    def __init__(self) -> None:
        self.buf = bytearray(_ENCAPSULATION)

    def align(self, n: int) -> None:
        self.buf += b'\x00' * ((-(len(self.buf) - 4)) % n)

    def u32(self, value: int) -> int:
        self.align(4)
        at = len(self.buf)
        self.buf += _U32.pack(value)
        return at

    def stamp(self) -> int:
        at = self.u32(0)
        self.buf += _U32.pack(0)
        return at

    def string(self, text: str) -> None:
        _append_strings(self.buf, (text,))

    def f64s(self, n: int, sequence: bool) -> int:
        """``n`` doubles (a sequence has its length first); returns the first one's offset."""
        if sequence:
            self.u32(n)
        self.align(8)
        at = len(self.buf)
        self.buf += b'\x00' * (8 * n)
        return at


class JointStateCodec:
    """``sensor_msgs/JointState`` with fixed joint names and ``n`` values per field."""

    def __init__(self, names, frame_id: str = '') -> None:
        b = _Builder()
        self.stamp_at = b.stamp()
        b.string(frame_id)
        b.u32(len(names))
        for name in names:
            b.string(name)
        n = len(names)
        self.position_at, self.velocity_at, self.effort_at = (b.f64s(n, True) for _ in range(3))
        self.buf = b.buf
        self.values = struct.Struct(f'<{n}d')

    def encode(self, stamp_ns: int, position, velocity, effort) -> bytes:
        """Serialized JointState of stamp ``stamp_ns`` (ns): positions, velocities, efforts."""
        buf, pack = self.buf, self.values.pack_into
        _STAMP.pack_into(buf, self.stamp_at, *_split_ns(stamp_ns))
        pack(buf, self.position_at, *position)
        pack(buf, self.velocity_at, *velocity)
        pack(buf, self.effort_at, *effort)
        return bytes(buf)


class Float64ArrayCodec:
    """``std_msgs/Float64MultiArray`` with a fixed layout and ``n`` values."""

    def __init__(self, layout, n: int) -> None:
        b = _Builder()
        b.u32(len(layout.dim))
        for dim in layout.dim:
            b.string(dim.label)
            b.u32(dim.size)
            b.u32(dim.stride)
        b.u32(layout.data_offset)
        self.data_at = b.f64s(n, True)
        self.buf = b.buf
        self.values = struct.Struct(f'<{n}d')

    def encode(self, values) -> bytes:
        """Serialized Float64MultiArray of ``values`` (as many as the codec was made for)."""
        self.values.pack_into(self.buf, self.data_at, *values)
        return bytes(self.buf)


class ImuCodec:
    """``sensor_msgs/Imu`` with a fixed frame and fixed covariances."""

    def __init__(self, frame_id: str, orientation_cov, angular_velocity_cov,
                 linear_acceleration_cov) -> None:
        b = _Builder()
        self.stamp_at = b.stamp()
        b.string(frame_id)
        self.orientation_at = b.f64s(4, False)
        cov = [b.f64s(9, False)]
        self.angular_velocity_at = b.f64s(3, False)
        cov.append(b.f64s(9, False))
        self.linear_acceleration_at = b.f64s(3, False)
        cov.append(b.f64s(9, False))
        self.buf = b.buf
        for at, values in zip(cov, (orientation_cov, angular_velocity_cov,
                                    linear_acceleration_cov)):
            struct.pack_into('<9d', self.buf, at, *values)

    def encode(self, stamp_ns: int, quaternion_xyzw, angular_velocity,
               linear_acceleration) -> bytes:
        """Serialized Imu of stamp ``stamp_ns`` (ns): orientation, rate, acceleration."""
        buf = self.buf
        _STAMP.pack_into(buf, self.stamp_at, *_split_ns(stamp_ns))
        struct.pack_into('<4d', buf, self.orientation_at, *quaternion_xyzw)
        struct.pack_into('<3d', buf, self.angular_velocity_at, *angular_velocity)
        struct.pack_into('<3d', buf, self.linear_acceleration_at, *linear_acceleration)
        return bytes(buf)


class ClockCodec:
    """``rosgraph_msgs/Clock``."""

    def __init__(self) -> None:
        b = _Builder()
        self.stamp_at = b.stamp()
        self.buf = b.buf

    def encode(self, stamp_ns: int) -> bytes:
        """Serialized rosgraph_msgs/Clock of ``stamp_ns`` (ns)."""
        _STAMP.pack_into(self.buf, self.stamp_at, *_split_ns(stamp_ns))
        return bytes(self.buf)


def encode_diagnostic_array(stamp_ns: int, level: bytes, name: str, message: str,
                            hardware_id: str, values: dict) -> bytes:
    """``diagnostic_msgs/DiagnosticArray`` with one ``DiagnosticStatus`` (header frame empty;
    ``values`` as ``KeyValue`` pairs, each value through ``str``); ``level`` is one of
    ``DiagnosticStatus.OK``, ``WARN``, ``ERROR``, ``STALE`` (one byte).

    Not a 1 kHz message, but a node publishes it from the loop's thread: built as a message
    object and converted by rclpy (22 key values) it cost 0.8-1.3 ms of one callback, that is
    a missed 1 kHz cycle, once a second per node (timed in the composed real-time stack, with
    the percentiles of the same callback); these bytes take about 20 us.
    """
    if not isinstance(level, bytes) or len(level) != 1:
        raise ValueError(f'level must be one byte (DiagnosticStatus.OK ...), got {level!r}')
    b = _Builder()
    b.buf += _STAMP.pack(*_split_ns(stamp_ns))
    b.string('')                                 # header.frame_id
    b.u32(1)                                     # one status
    b.buf += level
    _append_strings(b.buf, (name, message, hardware_id))
    b.u32(len(values))
    _append_strings(b.buf, [text for key, value in values.items() for text in (key, str(value))])
    return bytes(b.buf)


_PADDING = (b'', b'\x00', b'\x00\x00', b'\x00\x00\x00')


def _append_strings(buf: bytearray, texts) -> None:
    """CDR strings appended to ``buf``: each its 4-aligned length (with the NUL), then UTF-8
    and a NUL. One loop for many (a diagnostics message has about 50), no call per string."""
    pack = _U32.pack
    for text in texts:
        data = text.encode()
        buf += _PADDING[-(len(buf) - 4) % 4]
        buf += pack(len(data) + 1)
        buf += data
        buf += b'\x00'


# ---------------------------------------------------------------------------------- reading
class Stamp:
    """A parsed ``builtin_interfaces/Time``."""
    __slots__ = ('sec', 'nanosec')

    def __init__(self, sec: int, nanosec: int) -> None:
        self.sec, self.nanosec = sec, nanosec


class Header:
    """A parsed ``std_msgs/Header``."""
    __slots__ = ('stamp', 'frame_id')

    def __init__(self, stamp: Stamp, frame_id: str) -> None:
        self.stamp, self.frame_id = stamp, frame_id


class Vec:
    """A parsed Vector3 or Quaternion: x, y, z (and w)."""
    __slots__ = ('x', 'y', 'z', 'w')

    def __init__(self, x: float, y: float, z: float, w: float = 0.0) -> None:
        self.x, self.y, self.z, self.w = x, y, z, w


class JointStateView:
    """The fields of a parsed JointState the nodes read (positions etc. as tuples)."""
    __slots__ = ('header', 'name', 'position', 'velocity', 'effort')


class ImuView:
    """The fields of a parsed Imu the nodes read."""
    __slots__ = ('header', 'orientation', 'orientation_covariance0', 'angular_velocity',
                 'linear_acceleration')


class ArrayView:
    """A parsed Float64MultiArray: its ``data`` only."""
    __slots__ = ('data',)

    def __init__(self, data: tuple) -> None:
        self.data = data


class _Reader:
    __slots__ = ('raw', 'at')

    def __init__(self, raw: bytes) -> None:
        if len(raw) < 4 or raw[1] != 1:
            raise CdrError('not little-endian CDR')
        self.raw, self.at = raw, 4

    def align(self, n: int) -> None:
        self.at += (-(self.at - 4)) % n

    def u32(self) -> int:
        self.align(4)
        value = _U32.unpack_from(self.raw, self.at)[0]
        self.at += 4
        return value

    def stamp(self) -> Stamp:
        self.align(4)
        sec, nanosec = _STAMP.unpack_from(self.raw, self.at)
        self.at += 8
        return Stamp(sec, nanosec)

    def string(self) -> str:
        n = self.u32()
        if n == 0 or self.at + n > len(self.raw):
            raise CdrError('string runs past the message')
        text = self.raw[self.at:self.at + n - 1].decode()
        self.at += n
        return text

    def f64s(self, n: int | None = None) -> tuple:
        """A double sequence (``n`` None: its length comes first) or ``n`` fixed doubles."""
        if n is None:
            n = self.u32()
        if n == 0:
            return ()  # no alignment without an element (as Fast CDR writes it)
        self.align(8)
        if self.at + 8 * n > len(self.raw):
            raise CdrError(f'{n} doubles run past the message')
        values = struct.unpack_from(f'<{n}d', self.raw, self.at)
        self.at += 8 * n
        return values


def _guard(decode):
    @functools.wraps(decode)  # __wrapped__: the reader-level decoder, for field_offsets
    def wrapped(raw: bytes):
        try:
            return decode(_Reader(raw))
        except (struct.error, UnicodeDecodeError, CdrError, IndexError, TypeError) as exc:
            raise CdrError(f'malformed serialized message ({len(raw)} bytes): {exc}') from None
    return wrapped


class _OffsetReader(_Reader):
    """A :class:`_Reader` that notes where each header stamp and each run of doubles lies."""
    __slots__ = ('fields',)

    def __init__(self, raw: bytes) -> None:
        super().__init__(raw)
        self.fields = []

    def stamp(self) -> Stamp:
        self.align(4)
        self.fields.append(('stamp', self.at, 1))
        return super().stamp()

    def f64s(self, n: int | None = None) -> tuple:
        if n is None:
            n = self.u32()
        if n:
            self.align(8)
            self.fields.append(('f64', self.at, n))
        return super().f64s(n)


def field_offsets(decoder, raw: bytes) -> tuple:
    """Where the numbers of one serialized message lie, as ``decoder`` (one of the
    ``decode_*`` functions here) reads it: ``(kind, byte offset, count)`` in reading order,
    ``kind`` ``'stamp'`` (an ``int32`` sec and a ``uint32`` nanosec) or ``'f64'`` (``count``
    doubles). Every other byte (encapsulation, lengths, strings, padding) is structure: two
    messages of one length whose structure bytes are equal have their numbers at these same
    offsets (what :mod:`gimbal_analysis.bag_columns` relies on to read a stream at once).

    Raises
    ------
    CdrError
        If ``raw`` is not a message that ``decoder`` reads.
    """
    reader = _OffsetReader(raw)  # CdrError unless little-endian CDR
    try:
        decoder.__wrapped__(reader)
    except (struct.error, UnicodeDecodeError, IndexError, TypeError) as exc:
        raise CdrError(f'malformed serialized message ({len(raw)} bytes): {exc}') from None
    return tuple(reader.fields)


def message_runs(decoder, raw: bytes) -> tuple:
    """:func:`field_offsets` with the structure in between: every byte of ``raw`` in order, as
    runs ``(kind, byte offset, count)`` of kind ``'structure'`` (``count`` bytes), ``'stamp'``
    or ``'f64'`` (as in :func:`field_offsets`). Raises :class:`CdrError` as it does."""
    runs, at = [], 0
    for kind, offset, count in field_offsets(decoder, raw):
        if offset > at:
            runs.append(('structure', at, offset - at))
        runs.append((kind, offset, count))
        at = offset + 8 * count  # a stamp is 8 bytes, like a double
    if len(raw) > at:
        runs.append(('structure', at, len(raw) - at))
    return tuple(runs)


@_guard
def decode_joint_state(r: _Reader) -> JointStateView:
    """A serialized ``sensor_msgs/JointState`` as a view (names, positions... as tuples)."""
    msg = JointStateView()
    msg.header = Header(r.stamp(), r.string())
    count = r.u32()
    if count > 64:
        raise CdrError(f'{count} joint names')
    msg.name = tuple(r.string() for _ in range(count))
    msg.position, msg.velocity, msg.effort = r.f64s(), r.f64s(), r.f64s()
    return msg


@_guard
def decode_imu(r: _Reader) -> ImuView:
    """A serialized ``sensor_msgs/Imu`` as a view (of the covariances, only
    ``orientation_covariance[0]``: -1 says the message has no orientation, REP 145)."""
    msg = ImuView()
    msg.header = Header(r.stamp(), r.string())
    x, y, z, w = r.f64s(4)
    msg.orientation = Vec(x, y, z, w)
    msg.orientation_covariance0 = r.f64s(9)[0]
    msg.angular_velocity = Vec(*r.f64s(3))
    r.f64s(9)
    msg.linear_acceleration = Vec(*r.f64s(3))
    return msg


@_guard
def decode_float64_array(r: _Reader) -> ArrayView:
    """A serialized ``std_msgs/Float64MultiArray`` as a view of its data (layout skipped)."""
    dims = r.u32()
    if dims > 32:
        raise CdrError(f'{dims} layout dimensions')
    for _ in range(dims):
        r.string()
        r.u32()
        r.u32()
    r.u32()  # data_offset
    return ArrayView(r.f64s())


def _view_joint_state(template: JointStateView, numbers: tuple) -> JointStateView:
    msg = JointStateView()
    msg.header = Header(Stamp(numbers[0], numbers[1]), template.header.frame_id)
    msg.name = template.name
    a = 2 + len(template.position)
    b = a + len(template.velocity)
    msg.position, msg.velocity, msg.effort = numbers[2:a], numbers[a:b], numbers[b:]
    return msg


def _view_imu(template: ImuView, numbers: tuple) -> ImuView:
    # numbers: sec, nanosec, orientation (4), its covariance (9), angular velocity (3), its
    # covariance (9), linear acceleration (3)
    msg = ImuView()
    msg.header = Header(Stamp(numbers[0], numbers[1]), template.header.frame_id)
    msg.orientation = Vec(numbers[2], numbers[3], numbers[4], numbers[5])
    msg.orientation_covariance0 = numbers[6]
    msg.angular_velocity = Vec(numbers[15], numbers[16], numbers[17])
    msg.linear_acceleration = Vec(numbers[27], numbers[28], numbers[29])
    return msg


def _view_float64_array(template: ArrayView, numbers: tuple) -> ArrayView:
    return ArrayView(numbers)


def _getter(indices: list):
    """``values -> tuple(values[i] for i in indices)``, fast (``operator.itemgetter`` of one
    index gives the bare item, of none it does not exist)."""
    if len(indices) > 1:
        return operator.itemgetter(*indices)
    if indices:
        i = indices[0]
        return lambda values: (values[i],)
    return lambda values: ()


_VIEWS = {decode_joint_state: _view_joint_state, decode_imu: _view_imu,
          decode_float64_array: _view_float64_array}


class StreamDecoder:
    """``decoder`` (:func:`decode_joint_state`, :func:`decode_imu` or
    :func:`decode_float64_array`) for a stream whose messages are alike, as a loop's are: the
    same names, frame, layout and lengths, only the stamp and the numbers change.

    The first message is decoded in full and its layout learnt (:func:`message_runs`); a later
    one of that length is unpacked at once by one ``struct`` that also returns its structure
    bytes (lengths, strings, padding), and if they are the first one's its numbers are at the
    same offsets: the view is built from them and the first view's strings. Anything else (a
    new layout, a malformed message) goes to ``decoder`` itself, which then raises
    :class:`CdrError` or becomes the new layout. The views are the decoder's, value for value
    (``tests/test_cdr.py``). Measured in the same minutes: a joint state 3.6 us against 13.7 us,
    an IMU sample 5.5 against 12.6, a torque 1.8 against 6.8 (the composed stack decodes five or
    six a step: 9.5 % of its main thread in real time before, py-spy).
    """

    def __init__(self, decoder) -> None:
        if decoder not in _VIEWS:
            raise ValueError(f'no stream form of {getattr(decoder, "__name__", decoder)!r}')
        self.decoder, self._view = decoder, _VIEWS[decoder]
        self.size = -1  # no layout yet
        self._struct = self._structure = self._numbers = self._template = None
        self._template_structure = None

    def __call__(self, raw: bytes):
        """The view of the serialized message ``raw``, as ``decoder(raw)`` would give it.

        Raises
        ------
        CdrError
            ``raw`` is malformed (from ``decoder``; no layout is learnt from it).
        """
        if len(raw) == self.size:
            values = self._struct.unpack(raw)
            if self._structure(values) == self._template_structure:
                return self._view(self._template, self._numbers(values))
        msg = self.decoder(raw)  # CdrError for a malformed message: no layout learnt
        self._learn(raw, msg)
        return msg

    def _learn(self, raw: bytes, msg) -> None:
        fmt, kinds = ['<'], []
        for kind, _, count in message_runs(self.decoder, raw):
            if kind == 'structure':
                fmt.append(f'{count}s')
                kinds.append('s')
            else:
                fmt.append('iI' if kind == 'stamp' else f'{count}d')
                kinds += ['n'] * (2 if kind == 'stamp' else count)
        self._structure = _getter([i for i, k in enumerate(kinds) if k == 's'])
        self._numbers = _getter([i for i, k in enumerate(kinds) if k == 'n'])
        self._struct = struct.Struct(''.join(fmt))
        self._template, self._template_structure = msg, self._structure(self._struct.unpack(raw))
        self.size = len(raw)
