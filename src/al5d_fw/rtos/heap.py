"""Byte-exact models of FreeRTOS V7.6.0's heap_1.c, heap_2.c and heap_4.c (GCC, ARM_CM3).

The port has portBYTE_ALIGNMENT 8 and 4-byte pointers and size_t, so a block link
(``pxNextFreeBlock``, ``xBlockSize``) is two little-endian 32-bit words and
heapSTRUCT_SIZE is 8 bytes. All sizes are in bytes and all addresses are 32-bit byte
addresses; size_t arithmetic wraps modulo 2**32 as in the C.

``ucHeap[configTOTAL_HEAP_SIZE]`` is modelled as a byte array starting at a fixed address
(``base``, default :data:`DEFAULT_HEAP_BASE`). Every block header heap_2 and heap_4 write
really lives in that array. Their static list heads (``xStart``, and heap_2's ``xEnd``)
live in the same array just after ``ucHeap``, at the next 4-byte boundary, as .bss would put
them; only their addresses are ever compared, never used as heap space.

Where the C would corrupt memory (vPortFree of an address pvPortMalloc did not return, or
of one already freed) heap_2 and heap_4 raise :class:`HeapAssertError` instead, like a
configASSERT. heap_1's vPortFree is a no-op: the oracle builds heap_1 with configASSERT off,
so the memory is simply lost.
"""

from __future__ import annotations

from typing import Protocol

from al5d_fw.errors import Al5dError
from al5d_fw.rtos.config import FreeRTOSConfig

BYTE_ALIGNMENT = 8
"""portBYTE_ALIGNMENT of the GCC ARM_CM3 port, in bytes."""
BYTE_ALIGNMENT_MASK = BYTE_ALIGNMENT - 1
"""portBYTE_ALIGNMENT_MASK."""
STRUCT_SIZE = 8
"""heapSTRUCT_SIZE: sizeof(xBlockLink) rounded up to the alignment, in bytes."""
MINIMUM_BLOCK_SIZE = 2 * STRUCT_SIZE
"""heapMINIMUM_BLOCK_SIZE in bytes: a block is split only if more than this is left over."""
SIZE_T_MASK = 0xFFFF_FFFF
"""size_t (and pointers) are 32 bits wide."""
BLOCK_ALLOCATED_BIT = 0x8000_0000
"""heap_4's xBlockAllocatedBit: the top bit of size_t, set in xBlockSize of allocated blocks."""
NULL = 0
"""The null pointer as stored in a pxNextFreeBlock word."""
DEFAULT_HEAP_BASE = 0x1000_0400
"""Default address of ucHeap[0]: 8-aligned, in the LPC1756's local SRAM (0x1000_0000 on).

The firmware's linker map is not available, so this is a documented choice, not the board's
address. It only moves the addresses returned; free-byte figures do not depend on it.
"""
_WORD = 4


class HeapAssertError(Al5dError, AssertionError):
    """The model's configASSERT: vPortFree of an address that is not a live allocation."""


class Heap(Protocol):
    """The portable.h memory API, as the kernel model uses it."""

    def malloc(self, size: int) -> int | None:
        """pvPortMalloc(size bytes): address of the user block, None (NULL) on failure."""
        ...

    def free(self, address: int | None) -> None:
        """vPortFree(address); None is NULL and does nothing."""
        ...

    def free_bytes(self) -> int:
        """xPortGetFreeHeapSize(): free heap in bytes, as the C variable holds it."""
        ...


def _size_t(size: int) -> int:
    """Check that ``size`` (bytes) is a value a size_t parameter can hold."""
    if not 0 <= size <= SIZE_T_MASK:
        raise ValueError(f"a size_t holds 0..{SIZE_T_MASK}, not {size}")
    return size


def _aligned_heap_start(base: int) -> int:
    """pucAlignedHeap of V7.6.0: ``&ucHeap[portBYTE_ALIGNMENT] & ~portBYTE_ALIGNMENT_MASK``.

    This always skips 1 to 8 bytes of ``ucHeap`` (8 when ucHeap is already aligned).
    """
    return (base + BYTE_ALIGNMENT) & ~BYTE_ALIGNMENT_MASK & SIZE_T_MASK


def _round_up_to_alignment(size: int) -> int:
    """The C's alignment step on a size_t (bytes), wrapping modulo 2**32 as the C does."""
    if size & BYTE_ALIGNMENT_MASK:
        size = (size + BYTE_ALIGNMENT - (size & BYTE_ALIGNMENT_MASK)) & SIZE_T_MASK
    return size


def _statics_address(base: int, total_heap_size: int) -> int:
    """Address (bytes) of xStart: the first 4-byte boundary after ucHeap."""
    return (base + total_heap_size + _WORD - 1) & ~(_WORD - 1)


def _check_layout(total_heap_size: int, base: int) -> None:
    """Reject configurations the model does not cover (sizes and addresses in bytes)."""
    if not 4 * STRUCT_SIZE <= total_heap_size <= BLOCK_ALLOCATED_BIT - 1:
        raise ValueError(f"total_heap_size must be 32..2**31-1 bytes, not {total_heap_size}")
    if base <= NULL or _statics_address(base, total_heap_size) + 2 * STRUCT_SIZE > SIZE_T_MASK:
        raise ValueError(f"ucHeap at {base:#x} does not fit the 32-bit address space")


class _Ram:
    """Little-endian bytes at 32-bit addresses [base, base + length): ucHeap and xStart/xEnd."""

    def __init__(self, base: int, length: int) -> None:
        self._base = base
        self._bytes = bytearray(length)

    def read_word(self, address: int) -> int:
        """The 4-byte word at ``address``."""
        offset = self._offset(address)
        return int.from_bytes(self._bytes[offset : offset + _WORD], "little")

    def write_word(self, address: int, value: int) -> None:
        """Store ``value`` (taken modulo 2**32) as the 4-byte word at ``address``."""
        offset = self._offset(address)
        self._bytes[offset : offset + _WORD] = (value & SIZE_T_MASK).to_bytes(_WORD, "little")

    def _offset(self, address: int) -> int:
        offset = address - self._base
        if not 0 <= offset <= len(self._bytes) - _WORD:
            raise IndexError(f"word at {address:#x} is outside the modelled RAM")
        return offset


class _LinkedHeap:
    """What heap_2 and heap_4 share: block links in RAM and the live-allocation bookkeeping.

    Attributes: ``total_heap_size`` (configTOTAL_HEAP_SIZE, bytes), ``base`` (address of
    ucHeap[0]) and ``heap_start`` (pucAlignedHeap, the first block's address).
    """

    def __init__(self, total_heap_size: int, base: int, link_structs: int) -> None:
        _check_layout(total_heap_size, base)
        self.total_heap_size = total_heap_size
        self.base = base
        self.heap_start = _aligned_heap_start(base)
        self._start = _statics_address(base, total_heap_size)
        self._ram = _Ram(base, self._start + link_structs * STRUCT_SIZE - base)
        self._free_bytes_remaining = 0
        self._live: set[int] = set()

    def free_bytes(self) -> int:
        """xPortGetFreeHeapSize(): xFreeBytesRemaining, in bytes."""
        return self._free_bytes_remaining

    def ram_word(self, address: int) -> int:
        """The 32-bit word the model's RAM holds at ``address`` (for inspecting headers)."""
        return self._ram.read_word(address)

    def free_blocks(self) -> list[tuple[int, int]]:
        """The free list in list order, as (block address, xBlockSize) in bytes; no sentinels.

        Empty before the first pvPortMalloc, whose prvHeapInit() builds the list.
        """
        blocks = []
        block = self._next(self._start)
        while block != NULL and self._next(block) != NULL:
            blocks.append((block, self._size(block)))
            block = self._next(block)
        return blocks

    def _next(self, block: int) -> int:
        return self._ram.read_word(block)

    def _size(self, block: int) -> int:
        return self._ram.read_word(block + _WORD)

    def _set_next(self, block: int, next_block: int) -> None:
        self._ram.write_word(block, next_block)

    def _set_size(self, block: int, size: int) -> None:
        self._ram.write_word(block + _WORD, size)

    def _take_live(self, address: int) -> int:
        """Check ``address`` is a live allocation, retire it, return its block address."""
        if address not in self._live:
            raise HeapAssertError(
                f"vPortFree({address:#x}): not a block pvPortMalloc returned, or already freed"
            )
        self._live.remove(address)
        return address - STRUCT_SIZE

    @staticmethod
    def _wanted_size(size: int) -> int:
        """xWantedSize of a ``size``-byte request: plus the header, aligned, modulo 2**32."""
        if size == 0:
            return 0
        return _round_up_to_alignment((size + STRUCT_SIZE) & SIZE_T_MASK)


class Heap1:
    """heap_1.c: a bump allocator over ucHeap that never frees.

    A request of n bytes costs n rounded up to 8 bytes. Of configTOTAL_HEAP_SIZE bytes,
    configADJUSTED_HEAP_SIZE = total - 8 are usable, and an allocation must leave at least
    one byte of it unused (the C tests ``xNextFreeByte + xWantedSize < configADJUSTED_HEAP_SIZE``).
    Attributes as for heap_2/heap_4: ``total_heap_size`` (bytes), ``base`` (address of
    ucHeap[0]), ``heap_start`` (pucAlignedHeap, where the first allocation goes).
    """

    def __init__(self, total_heap_size: int, base: int = DEFAULT_HEAP_BASE) -> None:
        _check_layout(total_heap_size, base)
        self.total_heap_size = total_heap_size
        self.base = base
        self.heap_start = _aligned_heap_start(base)
        self._adjusted_heap_size = total_heap_size - BYTE_ALIGNMENT
        self._next_free_byte = 0

    def malloc(self, size: int) -> int | None:
        """pvPortMalloc(size bytes) of heap_1: the next aligned bytes, or None.

        A 0-byte request returns None: the C's overflow test ``new end > xNextFreeByte``
        fails for it. The C computes pucAlignedHeap on the first call; it equals
        :attr:`heap_start`, which has no other effect.
        """
        wanted = _round_up_to_alignment(_size_t(size))
        new_end = (self._next_free_byte + wanted) & SIZE_T_MASK
        if not self._next_free_byte < new_end < self._adjusted_heap_size:
            return None
        address = self.heap_start + self._next_free_byte
        self._next_free_byte = new_end
        return address

    def free(self, address: int | None) -> None:
        """vPortFree of heap_1: does nothing, the memory is lost (configASSERT off)."""

    def free_bytes(self) -> int:
        """xPortGetFreeHeapSize(): configADJUSTED_HEAP_SIZE - xNextFreeByte, in bytes."""
        return self._adjusted_heap_size - self._next_free_byte


class Heap2(_LinkedHeap):
    """heap_2.c: best fit from a free list sorted by size; freed blocks are never merged.

    A request of n > 0 bytes takes a block of (n + 8) rounded up to 8 bytes, or the whole
    chosen block when splitting would leave 16 bytes or less. ``xStart`` and ``xEnd`` are the
    list's sentinels; ``xEnd.xBlockSize`` is configADJUSTED_HEAP_SIZE so it ends every scan.
    """

    def __init__(self, total_heap_size: int, base: int = DEFAULT_HEAP_BASE) -> None:
        super().__init__(total_heap_size, base, link_structs=2)
        self._adjusted_heap_size = total_heap_size - BYTE_ALIGNMENT
        self._end = self._start + STRUCT_SIZE
        self._free_bytes_remaining = self._adjusted_heap_size
        self._initialised = False

    def malloc(self, size: int) -> int | None:
        """pvPortMalloc(size bytes) of heap_2: smallest adequate free block, or None.

        The first call (even one that fails) runs prvHeapInit(). The C accepts only
        ``0 < xWantedSize < configADJUSTED_HEAP_SIZE``; xWantedSize wraps modulo 2**32 as in
        the C (there is no overflow check), so a request of 0xFFFFFFF9..0xFFFFFFFF bytes
        gets an 8-byte block.
        """
        size = _size_t(size)
        if not self._initialised:
            self._heap_init()
        wanted = self._wanted_size(size)
        if not 0 < wanted < self._adjusted_heap_size:
            return None
        previous = self._start
        block = self._next(previous)
        while self._size(block) < wanted and self._next(block) != NULL:
            previous = block
            block = self._next(block)
        if block == self._end:
            return None
        self._set_next(previous, self._next(block))
        if self._size(block) - wanted > MINIMUM_BLOCK_SIZE:
            remainder = block + wanted
            self._set_size(remainder, self._size(block) - wanted)
            self._set_size(block, wanted)
            self._insert_block_into_free_list(remainder)
        self._free_bytes_remaining -= self._size(block)
        address = block + STRUCT_SIZE
        self._live.add(address)
        return address

    def free(self, address: int | None) -> None:
        """vPortFree(address) of heap_2: the block goes back on the size-sorted list, unmerged.

        Raises HeapAssertError for an address that is not a live allocation.
        """
        if address is None:
            return
        block = self._take_live(address)
        self._insert_block_into_free_list(block)
        self._free_bytes_remaining += self._size(block)

    def _heap_init(self) -> None:
        """prvHeapInit(): one free block of configADJUSTED_HEAP_SIZE bytes at pucAlignedHeap."""
        self._set_next(self._start, self.heap_start)
        self._set_size(self._start, 0)
        self._set_size(self._end, self._adjusted_heap_size)
        self._set_next(self._end, NULL)
        self._set_size(self.heap_start, self._adjusted_heap_size)
        self._set_next(self.heap_start, self._end)
        self._initialised = True

    def _insert_block_into_free_list(self, block: int) -> None:
        """prvInsertBlockIntoFreeList: before the first block at least as large (LIFO ties)."""
        size = self._size(block)
        iterator = self._start
        while self._size(self._next(iterator)) < size:
            iterator = self._next(iterator)
        self._set_next(block, self._next(iterator))
        self._set_next(iterator, block)


class Heap4(_LinkedHeap):
    """heap_4.c: first fit from an address-ordered free list that coalesces on free.

    The usable size xTotalHeapSize is (total - 8) rounded down to 8 bytes. The end marker
    pxEnd is a block link in the last 8 of them, so after the first call 8 fewer bytes are
    free. Before any call xPortGetFreeHeapSize() returns the static initial value of
    xFreeBytesRemaining, xTotalHeapSize. Allocated blocks carry BLOCK_ALLOCATED_BIT in
    xBlockSize and NULL in pxNextFreeBlock.
    """

    def __init__(self, total_heap_size: int, base: int = DEFAULT_HEAP_BASE) -> None:
        super().__init__(total_heap_size, base, link_structs=1)
        self._total_heap_size = (total_heap_size - BYTE_ALIGNMENT) & ~BYTE_ALIGNMENT_MASK
        self._free_bytes_remaining = self._total_heap_size
        self._end = NULL

    def malloc(self, size: int) -> int | None:
        """pvPortMalloc(size bytes) of heap_4: lowest-addressed adequate free block, or None.

        The first call (even one that fails, such as a 0-byte request) runs prvHeapInit().
        Requests with the top bit set fail at once; others need
        ``0 < xWantedSize <= xFreeBytesRemaining``.
        """
        size = _size_t(size)
        if self._end == NULL:
            self._heap_init()
        end = self._end
        if size & BLOCK_ALLOCATED_BIT:
            return None
        wanted = self._wanted_size(size)
        if not 0 < wanted <= self._free_bytes_remaining:
            return None
        previous = self._start
        block = self._next(previous)
        while self._size(block) < wanted and self._next(block) != NULL:
            previous = block
            block = self._next(block)
        if block == end:
            return None
        self._set_next(previous, self._next(block))
        if self._size(block) - wanted > MINIMUM_BLOCK_SIZE:
            remainder = block + wanted
            self._set_size(remainder, self._size(block) - wanted)
            self._set_size(block, wanted)
            self._insert_block_into_free_list(remainder, end)
        self._free_bytes_remaining -= self._size(block)
        self._set_size(block, self._size(block) | BLOCK_ALLOCATED_BIT)
        self._set_next(block, NULL)
        address = block + STRUCT_SIZE
        self._live.add(address)
        return address

    def free(self, address: int | None) -> None:
        """vPortFree(address) of heap_4: clear the allocated bit, insert and coalesce.

        Raises HeapAssertError for an address that is not a live allocation (the C's
        configASSERTs on the allocated bit and on pxNextFreeBlock == NULL).
        """
        if address is None:
            return
        block = self._take_live(address)
        self._set_size(block, self._size(block) & ~BLOCK_ALLOCATED_BIT)
        self._free_bytes_remaining += self._size(block)
        self._insert_block_into_free_list(block, self._end)

    def _heap_init(self) -> None:
        """prvHeapInit(): place pxEnd, make one free block before it."""
        end = self.heap_start + self._total_heap_size - STRUCT_SIZE
        self._set_next(self._start, self.heap_start)
        self._set_size(self._start, 0)
        self._set_size(end, 0)
        self._set_next(end, NULL)
        self._set_size(self.heap_start, self._total_heap_size - STRUCT_SIZE)
        self._set_next(self.heap_start, end)
        self._free_bytes_remaining -= STRUCT_SIZE
        self._end = end

    def _insert_block_into_free_list(self, block: int, end: int) -> None:
        """prvInsertBlockIntoFreeList: insert by address, merging with both neighbours."""
        iterator = self._start
        while self._next(iterator) < block:
            iterator = self._next(iterator)
        if iterator + self._size(iterator) == block:
            self._set_size(iterator, self._size(iterator) + self._size(block))
            block = iterator
        following = self._next(iterator)
        if block + self._size(block) == following and following != end:
            self._set_size(block, self._size(block) + self._size(following))
            self._set_next(block, self._next(following))
        else:
            self._set_next(block, following)
        if iterator != block:
            self._set_next(iterator, block)


def create_heap(config: FreeRTOSConfig, base: int = DEFAULT_HEAP_BASE) -> Heap:
    """The allocator config.heap selects, over config.total_heap_size bytes at ``base``."""
    if config.heap == 1:
        return Heap1(config.total_heap_size, base)
    if config.heap == 2:
        return Heap2(config.total_heap_size, base)
    if config.heap == 4:
        return Heap4(config.total_heap_size, base)
    raise ValueError(f"no heap_{config.heap}.c model")
