import torch

from model.saml.attention import AttentionBlock, MaskedMultiHeadAttention


def _inputs(b=3, nq=4, nk=5, d=16, seed=0):
    g = torch.Generator().manual_seed(seed)
    q = torch.randn(b, nq, d, generator=g)
    k = torch.randn(b, nk, d, generator=g)
    v = torch.randn(b, nk, d, generator=g)
    return q, k, v


def test_fully_masked_rows_are_exact_zeros_with_finite_gradient():
    torch.manual_seed(0)
    attn = MaskedMultiHeadAttention(16, 4)
    q, k, v = _inputs()
    q.requires_grad_(True)
    k.requires_grad_(True)
    mask = torch.ones(3, 5, dtype=torch.bool)
    mask[1] = False  # batch row 1 has no valid key
    out = attn(q, k, v, mask)
    assert torch.isfinite(out).all()
    assert torch.equal(out[1], torch.zeros_like(out[1]))
    assert out[0].abs().sum() > 0 and out[2].abs().sum() > 0
    out.sum().backward()
    assert torch.isfinite(q.grad).all() and torch.isfinite(k.grad).all()
    for p in attn.parameters():
        assert p.grad is not None and torch.isfinite(p.grad).all()


def test_masked_keys_have_zero_influence():
    torch.manual_seed(1)
    attn = MaskedMultiHeadAttention(16, 4)
    q, k, v = _inputs(seed=1)
    mask = torch.tensor([[1, 1, 0, 1, 0]] * 3, dtype=torch.bool)
    out = attn(q, k, v, mask)
    k2, v2 = k.clone(), v.clone()
    k2[:, [2, 4]] = 1e4 * torch.randn(3, 2, 16)  # huge masked keys must not win the softmax
    v2[:, [2, 4]] = -1e4
    out2 = attn(q, k2, v2, mask)
    assert torch.equal(out, out2)
    # Removing the masked keys altogether gives the same numbers.
    keep = [0, 1, 3]
    out3 = attn(q, k[:, keep], v[:, keep], mask[:, keep])
    assert torch.allclose(out, out3, atol=1e-6)


def test_float_and_bool_masks_agree_and_single_key_copies_its_value():
    torch.manual_seed(2)
    attn = MaskedMultiHeadAttention(8, 2)
    q, k, v = _inputs(b=2, nq=3, nk=4, d=8, seed=2)
    mask = torch.tensor([[1, 0, 0, 0], [0, 0, 1, 1]], dtype=torch.bool)
    assert torch.equal(attn(q, k, v, mask), attn(q, k, v, mask.float()))
    # With one valid key, every query receives out_proj(v_proj(value of that key)).
    out = attn(q, k, v, mask)
    expected = attn.out_proj(attn.v_proj(v[0, 0]))
    assert torch.allclose(out[0], expected.expand(3, 8), atol=1e-6)


def test_attention_block_keeps_query_information_when_no_key_is_valid():
    torch.manual_seed(3)
    block = AttentionBlock(16, 4)
    q, k, v = _inputs(seed=3)
    none_valid = torch.zeros(3, 5, dtype=torch.bool)
    out = block(q, k, v, none_valid)
    assert torch.isfinite(out).all()
    # The block reduces to LN(q) -> FFN residual: different queries stay different.
    assert (out[:, 0] - out[:, 1]).abs().max() > 1e-2
    expected = block.norm1(q)
    expected = block.norm2(expected + block.ffn(expected))
    assert torch.allclose(out, expected, atol=1e-6)


def test_heads_match_textbook_per_head_attention():
    """The head-masked broadcast form equals softmax(q_h k_h^T / sqrt(d_h)) v_h per head,
    concatenated and projected (float64, masked keys included)."""
    torch.manual_seed(2)
    attn = MaskedMultiHeadAttention(16, 4).double()
    q, k, v = (x.double() for x in _inputs(seed=2))
    mask = torch.tensor([[1, 1, 0, 1, 1], [1, 0, 0, 0, 0], [1, 1, 1, 1, 1]], dtype=torch.bool)
    heads = []
    qp, kp, vp = attn.q_proj(q), attn.k_proj(k), attn.v_proj(v)
    for h in range(4):
        sl = slice(4 * h, 4 * h + 4)
        logits = qp[..., sl] @ kp[..., sl].transpose(-1, -2) / 2.0
        logits = logits.masked_fill(~mask[:, None, :], float("-inf"))
        heads.append(torch.softmax(logits, -1) @ vp[..., sl])
    expected = attn.out_proj(torch.cat(heads, -1))
    assert torch.allclose(attn(q, k, v, mask), expected, atol=1e-12)
