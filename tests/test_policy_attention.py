"""Tests of dele.attention: the block mask table, key padding, QKNorm."""

from __future__ import annotations

import torch
from dele.attention import ACTION, CONDITION, FUTURE, attend, block_mask, qk_norm
from float_helpers import float_tol


def test_block_mask_is_the_papers_table():
    groups = torch.tensor([CONDITION] * 3 + [ACTION] * 2 + [FUTURE] * 2)
    m = block_mask(groups, groups)[0, 0]
    cond, act, fut = slice(0, 3), slice(3, 5), slice(5, 7)
    assert m[cond, cond].all() and not m[cond, act].any() and not m[cond, fut].any()  # L, O_t: each other only
    assert m[act, cond].all() and m[act, act].all() and not m[act, fut].any()  # A: L, O_t, A
    assert m[fut].all()  # O_{t+dt}: everything
    assert not m[:5, 5:].any()  # nothing but the future attends to the future


def test_padded_keys_are_masked_for_every_query():
    groups = torch.tensor([CONDITION] * 3 + [ACTION] * 2)
    valid = torch.tensor([[True, False, True, True, True]])
    m = block_mask(groups, groups, valid)
    assert m.shape == (1, 1, 5, 5)
    assert not m[0, 0, :, 1].any()
    assert m[0, 0, 3:, 0].all()


def test_qk_norm_is_unit_length_per_head_and_attend_respects_mask():
    x = torch.randn(2, 3, 4, 8)
    norms = qk_norm(x).norm(dim=-1)
    # two norms of 8 entries (8 squares summed, a root), one division: 2 * (8 + 1) + 1 roundings
    assert torch.allclose(norms, torch.ones(2, 3, 4), atol=float_tol(norms, terms=2 * (8 + 1) + 1), rtol=0)
    q, k, v = qk_norm(torch.randn(1, 2, 3, 4)), qk_norm(torch.randn(1, 2, 3, 4)), torch.randn(1, 2, 3, 4)
    mask = torch.tensor([[True, False, False]] * 3)[None, None]
    out = attend(q, k, v, mask, torch.full((2,), 2.0))
    # one key of weight 1 (a softmax over 3 logits, its sum of 3), a weighted sum of 3 values
    assert torch.allclose(out, v[:, :, :1].expand_as(out), atol=float_tol(v, terms=2 * 3 + 3), rtol=0)
