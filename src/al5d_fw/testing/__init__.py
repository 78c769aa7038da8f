"""Testing one's own work against the emulated board (docs/testing.md).

- :mod:`al5d_fw.testing.plugin`: the pytest plugin (entry point ``pytest11``, name
  ``al5d_fw``; ``-p no:al5d_fw`` turns it off): the fixtures ``al5d_board``, ``al5d_served``,
  ``al5d_client`` and ``al5d_golden``, the marker ``al5d`` and ``--al5d-force-regen``.
- :mod:`al5d_fw.testing.strategies`: Hypothesis strategies for messages (valid and of each
  malformed class), programs, poses, joint vectors and SLIP-heavy byte streams.

The expectation helpers themselves (``wait_for_reply``, ``expect_logger``, ``expect_idle``,
``expect_matches``, ``expect_healthy``) are methods of :class:`~al5d_fw.board.Board` and
:class:`~al5d_fw.host.client.Client` (:mod:`al5d_fw.expect`).
"""
