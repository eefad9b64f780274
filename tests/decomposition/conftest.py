"""Fixtures of the decomposition tests: an LZF compressor for binary_compressed PCD files."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def lzf_compress():
    """A greedy LZF compressor (liblzf format), written from the format's description, to
    make binary_compressed PCD files with back-references."""

    def _compress(data: bytes) -> bytes:
        """A greedy LZF compressor (liblzf format): literal runs of up to 32 bytes and
        back-references of 3-264 bytes up to 8192 bytes back, found through a 3-byte table."""
        out, literal, last = bytearray(), bytearray(), {}

        def flush():
            for start in range(0, len(literal), 32):
                chunk = literal[start:start + 32]
                out.append(len(chunk) - 1)
                out.extend(chunk)
            literal.clear()

        i = 0
        while i < len(data):
            key = data[i:i + 3]
            ref = last.get(key) if len(key) == 3 else None
            if len(key) == 3:
                last[key] = i
            if ref is None or i - ref > 8192:
                literal.append(data[i])
                i += 1
                continue
            length, longest = 3, min(264, len(data) - i)
            while length < longest and data[ref + length] == data[i + length]:
                length += 1
            flush()
            offset, code = i - ref - 1, length - 2
            if code < 7:
                out.append((code << 5) | (offset >> 8))
            else:
                out += bytes([(7 << 5) | (offset >> 8), code - 7])
            out.append(offset & 0xFF)
            i += length
        flush()
        return bytes(out)

    return _compress
