"""SerialCOM.c: UART3, its receive interrupt, SerialCOMTask and the packet sender.

- :func:`UART_Init`: 57600 baud 8N1 from PCLK 25 MHz (DLL 19, DivAddVal 3, MulVal 7), FIFOs
  on with an RX trigger level of 1 byte, the RBR interrupt enabled.
- :func:`UART3_IRQHandler`: reads U3RBR while U3LSR.RDR is set and puts each byte into
  xSerialReceive with xQueueSendFromISR (a full queue drops the byte, as 7.6.0 does); asks
  for a switch at its exit when a task was woken (portEND_SWITCHING_ISR).
- :func:`SerialCOMTask` ("SCOM", priority 4, Fig. 24): takes bytes from xSerialReceive,
  assembles SLIP packets and checks them with :class:`~al5d_fw.protocol.PacketReceiver`,
  answers a bad packet (SENDAGAIN on a CRC mismatch, else LOGGER), and dispatches the good
  ones; IDs below 13, PWMON and PWMOFF give SemaphoreCOM.
- :func:`SendPacket`: frames a message, keeps it as the last packet sent (not SENDAGAIN
  itself) and writes it to U3THR, all under the mutex; :func:`UARTSend` waits for THRE by
  busy-waiting (the CPU stays with the sender) and writes up to 16 bytes per THRE.
"""

from __future__ import annotations

from al5d_fw.firmware.common import CENTI, LedState, Mode
from al5d_fw.firmware.common_h import Firmware
from al5d_fw.firmware.pwm_driver import PWMOn
from al5d_fw.mcu import DIVISORS_57600
from al5d_fw.mcu.uart import (
    FCR_FIFO_ENABLE,
    FCR_RX_RESET,
    FCR_TX_RESET,
    IER_RBR,
    LCR_DLAB,
    LSR_RDR,
    LSR_THRE,
)
from al5d_fw.protocol import (
    MESSAGE_SPECS,
    Command,
    Coordinate,
    FreeHeap,
    Logger,
    Message,
    MessageId,
    PacketReceiver,
    Program,
    Rejection,
    Speed,
    TaskList,
    frame,
)
from al5d_fw.rtos.calls import TaskBody
from al5d_fw.rtos.config import PORT_MAX_DELAY

LCR_8N1 = 0x03
"""U3LCR: 8 data bits, 1 stop bit, no parity, DLAB = 0."""

POSE_FIELDS = {
    MessageId.X: ("x", Mode.XYZ),
    MessageId.Y: ("y", Mode.XYZ),
    MessageId.Z: ("z", Mode.XYZ),
    MessageId.BETA: ("beta", Mode.XYZ),
    MessageId.ALPHA: ("alpha", Mode.ALPHAGRIP),
    MessageId.GRIP: ("grip", Mode.ALPHAGRIP),
}
"""Coordinate IDs that set a field of the Cartesian pose, and the mode they select."""
JOINT_FIELDS = {
    MessageId.Q0: "q0",
    MessageId.Q1: "q1",
    MessageId.Q2: "q2",
    MessageId.Q3: "q3",
}
"""Coordinate IDs that set a joint (degrees on the wire, centidegrees inside): mode ANGLES."""
START_COMMANDS = frozenset({MessageId.STARTPOS, MessageId.PWMON, MessageId.PWMOFF})
"""The commands that send MainControlTask to the start position (they give SemaphoreCOM)."""


def UART_Init(fw: Firmware) -> None:  # noqa: N802
    """UART3: FIFOs on and reset, 57600 baud, 8N1, receive interrupt on (trigger 1 byte)."""
    uart = fw.hw.uart
    divisors = DIVISORS_57600
    uart.write_fcr(FCR_FIFO_ENABLE | FCR_RX_RESET | FCR_TX_RESET)
    uart.write_lcr(LCR_DLAB)
    uart.write_dll(divisors.dll)
    uart.write_dlm(divisors.dlm)
    uart.write_lcr(LCR_8N1)
    uart.write_fdr(divisors.fdr)
    uart.write_ier(IER_RBR)


def UART3_IRQHandler(fw: Firmware) -> bool:  # noqa: N802
    """Every received byte into xSerialReceive; True: a woken task wants the CPU."""
    uart = fw.hw.uart
    higher_priority_task_woken = False
    while uart.read_lsr() & LSR_RDR:
        _result, woken = fw.xSerialReceive.send_from_isr(bytes((uart.read_rbr(),)))
        higher_priority_task_woken = higher_priority_task_woken or woken
    return higher_priority_task_woken


def UARTSend(fw: Firmware, data: bytes) -> TaskBody:  # noqa: N802
    """Write ``data`` to U3THR: wait for THRE (busy), then up to ``uart_tx_chunk`` bytes."""
    uart = fw.hw.uart
    chunk = fw.config.uart_tx_chunk
    for start in range(0, len(data), chunk):
        while not uart.read_lsr() & LSR_THRE:
            yield fw.kernel.compute(fw.config.uart_poll_cycles)
        for byte in data[start : start + chunk]:
            uart.write_thr(byte)


def SendPacket(fw: Firmware, message: Message) -> TaskBody:  # noqa: N802
    """Send ``message`` framed by the wire profile; keep it for SENDAGAIN (mutex held)."""
    packet = frame(message, fw.profile)
    yield fw.xMutex.take(PORT_MAX_DELAY)
    if message.id is not MessageId.SENDAGAIN:
        fw.g.last_packet = packet
    yield from UARTSend(fw, packet)
    yield fw.xMutex.give()


def SendAgain(fw: Firmware) -> TaskBody:  # noqa: N802
    """Repeat the last packet sent, byte for byte (nothing before the first one)."""
    yield fw.xMutex.take(PORT_MAX_DELAY)
    yield from UARTSend(fw, fw.g.last_packet)
    yield fw.xMutex.give()


def SerialCOMTask(fw: Firmware) -> TaskBody:  # noqa: N802
    """SCOM: assemble packets byte by byte, answer bad ones, dispatch good ones (Fig. 24)."""
    receiver = PacketReceiver(fw.profile)
    while True:
        _result, item = yield fw.xSerialReceive.receive(PORT_MAX_DELAY)
        packet = receiver.feed(item[0])
        if packet is None:
            continue
        if isinstance(packet, Rejection):
            yield from SendPacket(fw, packet.reply())
        else:
            yield from ProcessPacket(fw, packet)


def ProcessPacket(fw: Firmware, message: Message) -> TaskBody:  # noqa: N802
    """Act on one good packet (Table 3); the globals change under the mutex."""
    spec = MESSAGE_SPECS[message.id]
    if not spec.sent_by_pc:
        yield from SendPacket(fw, Logger(f"{message.id.name}: not a PC->MCU message"))
        return
    if isinstance(message, Command):
        yield from ProcessCommand(fw, message.id)
        return
    g = fw.g
    yield fw.xMutex.take(PORT_MAX_DELAY)
    if isinstance(message, Coordinate):
        if message.id in POSE_FIELDS:
            name, mode = POSE_FIELDS[message.id]
            g.pose = g.pose._replace(**{name: message.value})
            g.mode = mode
        else:
            joint = JOINT_FIELDS[message.id]
            g.joint_request = g.joint_request._replace(**{joint: message.value * CENTI})
            g.mode = Mode.ANGLES
    elif isinstance(message, Program):
        g.program = message.commands
        g.paused = False
        g.mode = Mode.AUTO
    elif isinstance(message, Speed):
        g.speed = message.percent
    yield fw.xMutex.give()
    if spec.moves_arm:
        yield fw.SemaphoreCOM.give()


def ProcessCommand(fw: Firmware, command: MessageId) -> TaskBody:  # noqa: N802
    """The messages without data."""
    g = fw.g
    if command is MessageId.QFREEHEAP:
        yield from SendPacket(fw, FreeHeap(fw.kernel.free_heap_size()))
    elif command is MessageId.QTASKLIST:
        text = yield fw.kernel.task_list()
        yield from SendPacket(fw, TaskList(text[: TaskList.MAX_LEN]))
    elif command is MessageId.SENDAGAIN:
        yield from SendAgain(fw)
    elif command is MessageId.RESET:
        fw.hw.system_reset()
    elif command in START_COMMANDS:
        yield fw.xMutex.take(PORT_MAX_DELAY)
        if command is MessageId.PWMON:
            PWMOn(fw)
            g.led = LedState.ON
        g.pwm_off_request = command is MessageId.PWMOFF
        if not g.pwm_off_request:
            g.pwm_off_pending = False
        g.mode = Mode.STARTPOS
        yield fw.xMutex.give()
        yield fw.SemaphoreCOM.give()
    else:
        yield fw.xMutex.take(PORT_MAX_DELAY)
        if command is MessageId.PAUSE or command is MessageId.CONTINUE:
            g.paused = command is MessageId.PAUSE
        else:
            g.cyclic = command is MessageId.CYCLIC
        yield fw.xMutex.give()
