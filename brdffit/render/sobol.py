"""Low-discrepancy samples for the renderer: padded, shuffled, Owen-scrambled Sobol' points (Burley 2020).

Sources
- Sobol', "On the distribution of points in a cube and the approximate evaluation of integrals", USSR Comput.
  Math. Math. Phys. 7(4), 1967; direction numbers as tabulated by Joe & Kuo, "Constructing Sobol sequences with
  better two-dimensional projections", SIAM J. Sci. Comput. 30(5), 2008. Only the first two dimensions are used:
  dimension 0 has the identity generator matrix (the van der Corput radical inverse: the bit-reversed index);
  dimension 1 has the primitive polynomial x + 1 (degree s = 1, m_1 = 1), so its direction numbers obey
  v_1 = 1/2, v_k = v_(k-1) xor (v_(k-1) / 2): column k-1 of the upper-triangular Pascal matrix mod 2,
  digit r of v_(j+1) = C(j, r) mod 2. The two together are a (0, 2)-sequence in base 2: every aligned block of
  2^m consecutive points is a (0, m, 2)-net (one point in every elementary interval of area 2^-m).
- Owen, "Randomly permuted (t, m, s)-nets and (t, s)-sequences", Monte Carlo and Quasi-Monte Carlo Methods in
  Scientific Computing, Springer LNS 106, 1995: nested uniform scrambling keeps the net property and makes each
  point uniform on [0, 1)^2.
- Laine & Karras, "Stratified sampling for stochastic transparency", Computer Graphics Forum 30(4) (EGSR), 2011:
  a hash built from `x += seed` and `x ^= x * even` changes each bit only as a function of the bits below it,
  i.e. a nested permutation; applied to the bit-reversed fraction it is an Owen scramble.
- Burley, "Practical Hash-based Owen Scrambling", JCGT 9(4), 2020: the constants of that hash (Listing 1), the
  nested uniform scramble = reverse(LK(reverse(x), seed)) (Listing 2), the *shuffle* (Owen-scrambling the sample
  index, which reorders the sequence while every aligned power-of-two prefix stays an aligned block of it) and
  the *padding* (each pair of dimensions is its own shuffled, scrambled (0, 2)-sequence with independent seeds).
- Dimensions 2 and 3 (`sample_4d` only) are Joe & Kuo's dimensions 3 and 4: primitive polynomials x² + x + 1
  (s = 2, a = 1, m = 1, 3) and x³ + x + 1 (s = 3, a = 1, m = 1, 3, 1), direction numbers by Bratley & Fox's
  recurrence m_k = 2a_1 m_(k−1) ⊕ … ⊕ 2^(s−1) a_(s−1) m_(k−s+1) ⊕ 2^s m_(k−s) ⊕ m_(k−s) (ACM TOMS 14(1), 1988,
  Algorithm 659). The four dimensions of one index, Owen-scrambled each with its own seed, are a 4-D sequence:
  its points are stratified jointly, which padded pairs are not.

The shuffle here permutes only the low `block_log2` bits of the index (the low bits of the Owen-scrambled
index; the high bits are kept), so for every pixel and dimension pair each aligned block of 2^block_log2
indices is exactly the corresponding block of the Sobol' sequence, merely reordered; inside a block the
permutation is itself an Owen scramble of the index, so every aligned sub-block of 2^m < 2^block_log2 samples
is an aligned block of the sequence too, and every power-of-two prefix of a pixel's samples is a (0, m, 2)-net
for any block_log2. block_log2 = 32 is Burley's full shuffle; block_log2 = 0 is no shuffle (the dimension
pairs of a pixel then see the same index and are correlated: use block_log2 >= 4 or so).

Every function is elementwise pure jnp uint32 arithmetic (wrapping), so it broadcasts over arrays, and works
under jax.jit / jax.vmap with scalar or array inputs, like `sampling.uniform`.
"""

from __future__ import annotations

import jax.numpy as jnp

from brdffit.render.sampling import pcg_hash

F32 = jnp.float32
_U = jnp.uint32

#: Burley 2020, Listing 1: the even multipliers of the Laine–Karras permutation
LK_CONSTANTS = (0x6C50B47C, 0xB82F1E52, 0xC7AFE638, 0x8D22F6E6)

_SALT_2D = 0x2545F491
_SALT_1D = 0x68E31DA4
_TAG_SHUFFLE = 0x1B56C4E9
_TAG_X = 0x7FEB352D
_TAG_Y = 0x846CA68B


def _u32(x):
    return jnp.asarray(x).astype(_U)


def reverse_bits(x):
    """The 32 bits of x in reverse order (five masked swaps: halves of pairs, nibbles, bytes, words)."""
    x = _u32(x)
    x = ((x >> _U(1)) & _U(0x55555555)) | ((x & _U(0x55555555)) << _U(1))
    x = ((x >> _U(2)) & _U(0x33333333)) | ((x & _U(0x33333333)) << _U(2))
    x = ((x >> _U(4)) & _U(0x0F0F0F0F)) | ((x & _U(0x0F0F0F0F)) << _U(4))
    x = ((x >> _U(8)) & _U(0x00FF00FF)) | ((x & _U(0x00FF00FF)) << _U(8))
    return (x >> _U(16)) | (x << _U(16))


def _pascal_digits(i):
    """The digits of Sobol' dimension 1 for index i, digit r (weight 2^-(r+1)) in bit r (reversed order).

    y = xor over the set bits j of i of v_(j+1), and digit r of v_(j+1) is C(j, r) mod 2, which by Lucas'
    theorem is 1 iff the bits of r are a subset of those of j. So digit r = xor of the index bits i_j over the
    5-bit positions j ⊇ r: a sum over supersets, computed in place by one pass per position bit b
    (for every r with bit b clear: a_r ^= a_(r + 2^b)), i.e. z ^= (z >> 2^b) & [positions with bit b clear].
    Ten elementwise ops instead of a 32-step loop over the direction numbers."""
    z = _u32(i)
    z = z ^ ((z >> _U(1)) & _U(0x55555555))
    z = z ^ ((z >> _U(2)) & _U(0x33333333))
    z = z ^ ((z >> _U(4)) & _U(0x0F0F0F0F))
    z = z ^ ((z >> _U(8)) & _U(0x00FF00FF))
    return z ^ (z >> _U(16))


def sobol0(i):
    """Sobol' dimension 0 as a 32-bit fraction (value = result / 2^32): the van der Corput radical inverse of i
    in base 2, i.e. its bit reversal (identity generator matrix)."""
    return reverse_bits(i)


def sobol1(i):
    """Sobol' dimension 1 as a 32-bit fraction: xor of the direction numbers v_(j+1) (columns of the Pascal
    matrix mod 2; Joe & Kuo's dimension 2, polynomial x + 1, m_1 = 1) for the set bits j of i (direct form,
    no Gray code). (sobol0, sobol1) is a (0, 2)-sequence in base 2."""
    return reverse_bits(_pascal_digits(i))


def laine_karras(x, seed):
    """The Laine–Karras nested permutation with Burley's constants (Burley 2020, Listing 1): each output bit is
    the input bit xor a function of the lower bits (adding a seed and xor-ing with multiples by even
    constants only carry upwards), so it is a bijection that is 'nested' from the least significant bit."""
    x = _u32(x) + _u32(seed)
    for c in LK_CONSTANTS:
        x = x ^ (x * _U(c))
    return x


def owen_scramble(x, seed):
    """Nested uniform (Owen) scramble of the 32-bit fraction x (Burley 2020, Listing 2): the Laine–Karras
    permutation on the reversed bits, so digit r is flipped by a hash of the seed and of the digits above it.
    A bijection on 32-bit words that maps every aligned dyadic interval onto an aligned dyadic interval of the
    same length (so (0, m, 2)-nets stay nets)."""
    return reverse_bits(laine_karras(reverse_bits(x), seed))


def _low_mask(block_log2):
    """2^block_log2 − 1 as uint32 (block_log2 in 0..32; a Python int or a traced integer)."""
    b = jnp.asarray(block_log2)
    low = (_U(1) << jnp.clip(b, 0, 31).astype(_U)) - _U(1)
    return jnp.where(b >= 32, _U(0xFFFFFFFF), low)


def shuffle(index, seed, block_log2=32):
    """Index permutation that is a bijection inside each aligned block of 2^block_log2 indices (the high bits
    are kept): the low bits of the Owen-scrambled index (Burley 2020: scrambling the index). Bit j of the
    scrambled index depends only on bits >= j, so the low bits of each block get their own permutation (the
    block number is part of the hash), and every aligned sub-block of 2^m indices maps onto an aligned block."""
    index = _u32(index)
    mask = _low_mask(block_log2)
    return (index & ~mask) | (owen_scramble(index, seed) & mask)


def to_float(x):
    """A 32-bit fraction as float32 in [0, 1) from its top 24 bits (exact, strictly below 1)."""
    return (_u32(x) >> _U(8)).astype(F32) * F32(1.0 / 16777216.0)


def _seeds(k, dim, salt):
    base = pcg_hash(_u32(k) ^ pcg_hash(_u32(dim) * _U(0x9E3779B1) + _U(salt)))
    return pcg_hash(base ^ _U(_TAG_SHUFFLE)), pcg_hash(base ^ _U(_TAG_X)), pcg_hash(base ^ _U(_TAG_Y))


def pair_seeds(k, dim):
    """(shuffle seed, x scramble seed, y scramble seed) of dimension pair `dim` of pixel key `k`: independent
    hashes of (k, dim, tag) (PCG hash, as `sampling`)."""
    return _seeds(k, dim, _SALT_2D)


def scrambled_sobol_2d(index, seed_x, seed_y):
    """The Owen-scrambled (0, 2)-sequence point number `index`, as 32-bit fractions (x, y):
    owen_scramble(sobol0(i), seed_x), owen_scramble(sobol1(i), seed_y), with the reversals that cancel
    removed (owen(reverse(w)) = reverse(LK(w)))."""
    index = _u32(index)
    x = reverse_bits(laine_karras(index, seed_x))
    y = reverse_bits(laine_karras(_pascal_digits(index), seed_y))
    return x, y


def _pair(index, seeds, block_log2=32):
    """(u, v) float32 of the (0, 2)-sequence point `index` randomised by seeds = (shuffle, x scramble, y scramble)."""
    s_shuffle, s_x, s_y = seeds
    x, y = scrambled_sobol_2d(shuffle(index, s_shuffle, block_log2), s_x, s_y)
    return to_float(x), to_float(y)


def sample_2d(k, index, dim, block_log2=32):
    """Sample number `index` (uint32) of dimension pair `dim` of the pixel with key `k` (`sampling.key(...)`):
    (u, v) float32 in [0, 1). The index is shuffled inside its block of 2^block_log2 (per pixel and pair),
    then both coordinates of that Sobol' point are Owen-scrambled with seeds of their own (padding: every
    pair of dimensions is an independent randomisation of the same (0, 2)-sequence). Elementwise; arguments
    broadcast."""
    return _pair(index, pair_seeds(k, dim), block_log2)


def sample_1d(k, index, dim, block_log2=32):
    """1-D sample number `index` of dimension `dim` of pixel key `k`: the shuffled, Owen-scrambled van der
    Corput sequence (Sobol' dimension 0), float32 in [0, 1), seeds independent of `sample_2d`'s. Every
    aligned block of 2^m samples has one point in each interval [j/2^m, (j+1)/2^m)."""
    s_shuffle, s_x, _ = _seeds(k, dim, _SALT_1D)
    return to_float(reverse_bits(laine_karras(shuffle(index, s_shuffle, block_log2), s_x)))


def _direction_numbers(s: int, a: int, m: tuple[int, ...]) -> tuple[int, ...]:
    """The 32 direction numbers V_k = m_k 2^(32−k) (k = 1..32, as 32-bit fractions) of the Sobol' dimension with
    primitive polynomial of degree s and coefficients a (the bits of a are a_1 … a_(s−1), a_1 the highest) and
    initial m_1 … m_s (Bratley & Fox 1988's recurrence, module docstring)."""
    m = list(m)
    for k in range(len(m), 32):
        new = m[k - s] ^ (m[k - s] << s)
        for j in range(1, s):
            if (a >> (s - 1 - j)) & 1:
                new ^= m[k - j] << j
        m.append(new)
    return tuple((m[k] << (32 - (k + 1))) & 0xFFFFFFFF for k in range(32))


#: Joe & Kuo's dimensions 3 and 4 (`sample_4d`'s dimensions 2 and 3)
_V2 = _direction_numbers(2, 1, (1, 3))
_V3 = _direction_numbers(3, 1, (1, 3, 1))


def _sobol_direct(i, v):
    """Sobol' point i of the dimension with direction numbers v (32-bit fractions): the xor of v_(j+1) over the set
    bits j of i (direct form)."""
    i = _u32(i)
    x = jnp.zeros_like(i)
    for j, vj in enumerate(v):
        x = x ^ jnp.where(((i >> _U(j)) & _U(1)) == _U(1), _U(vj), _U(0))
    return x


def sobol2(i):
    """Sobol' dimension 2 (Joe & Kuo's dimension 3, polynomial x² + x + 1) as a 32-bit fraction."""
    return _sobol_direct(i, _V2)


def sobol3(i):
    """Sobol' dimension 3 (Joe & Kuo's dimension 4, polynomial x³ + x + 1) as a 32-bit fraction."""
    return _sobol_direct(i, _V3)


_SALT_4D = 0x3C6EF372


def _first_pair_seeds_4d(k):
    """(shuffle, dimension 0, dimension 1) seeds of `sample_4d` for pixel key `k`: its (0, 1) pair is `_pair` with
    these, the shuffle shared by all four dimensions."""
    return _seeds(k, 0, _SALT_4D)


def sample_4d(k, index, block_log2=32):
    """Sample number `index` of the 4-D sequence of pixel key `k`: Sobol' dimensions 0–3 of one shuffled index,
    each Owen-scrambled with a seed of its own, as float32 in [0, 1). Dimensions (0, 1) are a (0, 2)-sequence
    as in `sample_2d`; (2, 3) one with t = 1; all four are stratified jointly (the t-values of
    tests/test_render_sobol.py). The tracer takes its first shading step's lobe sample from (0, 1) and the pixel
    jitter from (2, 3), so that a pixel's positions and its lobe directions are stratified together: where a sharp
    lobe mirrors the edge of a light, that is what converges (benchmarks/RESULTS.md, "One 4-D sequence for the
    jitter and the first lobe sample")."""
    s_shuffle, s0, s1 = _first_pair_seeds_4d(k)
    _, s2, s3 = _seeds(k, 1, _SALT_4D)
    i = shuffle(index, s_shuffle, block_log2)
    x0, x1 = scrambled_sobol_2d(i, s0, s1)
    x2, x3 = owen_scramble(sobol2(i), s2), owen_scramble(sobol3(i), s3)
    return to_float(x0), to_float(x1), to_float(x2), to_float(x3)


def jitter(k, index):
    """The pixel jitter of sample `index` of pixel key `k`: dimensions (2, 3) of `sample_4d`."""
    return sample_4d(k, index)[2:]


#: dimension pairs of the tracer's padded samples: per shading step of the ray tree DIMS_PER_STEP pairs (cosine,
#: GGX lobe, map light sample) and 1-D dimensions (glass branch; `brdffit.render.trace`); the jitter and the first
#: step's lobe sample come from `sample_4d`
DIMS_PER_STEP = 4


def step_numbers(rnd):
    """The 6 sample numbers of an environment estimate at one shading step rnd = (pixel key, sample, step):
    cosine (u0, u1), GGX lobe (u2, u3) and map light sample (u4, u5) — each pair from its own padded,
    Owen-scrambled Sobol' dimensions, so that every technique's samples of a pixel are stratified over its
    samples (Burley 2020); at step 0 the lobe pair is dimensions (0, 1) of `sample_4d`, stratified jointly with
    the pixel jitter."""
    pk, s, step = rnd
    base = DIMS_PER_STEP * step.astype(jnp.uint32)
    u0, u1 = sample_2d(pk, s, base + 1)
    # one lobe pair: at step 0 with sample_4d's (0, 1) seeds (the same point as sample_4d's), else its padded pair's
    lobe_seeds = [jnp.where(step == 0, a, b) for a, b in zip(_first_pair_seeds_4d(pk), pair_seeds(pk, base + 2),
                                                              strict=True)]
    u2, u3 = _pair(s, lobe_seeds)
    u4, u5 = sample_2d(pk, s, base + 3)
    return [u0, u1, u2, u3, u4, u5]
