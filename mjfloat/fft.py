"""Unnormalised inverse 2-D FFTs of the FFT ocean's spectra, on a Warp device.

``InverseFFT2`` transforms B complex N×N blocks as ``numpy.fft.ifft2(x) · N²`` does (a Fourier series: the
amplitudes are the series coefficients), and leaves each result transposed: block rows k_x, columns k_y in,
rows y, columns x out. Two implementations compute the same transform, each the default on one device:

- **CUDA:** Warp's tile FFT (cuFFTDx), one row per block, two row passes; the second reads the first's output
  through a transposed view, so no transpose pass runs.
- **CPU:** Warp's CPU tile FFT is a scalar radix-2 loop whose twiddles come from a running product, a chain
  of dependent multiplies; a 256² refresh spent 5.4 ms in it. Here each block is an array of 8-wide float
  vectors along the rows, so that every butterfly between two rows acts on eight columns at once (vectorised
  by the compiler, AVX2 on x86). A column pass is an iterative radix-4 decimation-in-time FFT (two radix-2
  stages fused; Cooley & Tukey 1965; e.g. Van Loan 1992, *Computational Frameworks for the FFT*, §1.4)
  over rows taken in bit-reversed order, with twiddles read from a float64-accurate table. A transpose
  between the two column passes puts the rows back into bit-reversed order for the second. Warp has no lane
  shuffle, so the transpose (and the ocean's pack of the results into grid nodes) moves 8×8 tiles through
  registers in native snippets (``wp.func_native``) of clang vector shuffles, with a scalar branch for NVRTC.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import warp as wp

LANES = wp.constant(8)
"""Columns per vector of the CPU layout: one AVX2 register of float32."""

lane_vector = wp.types.vector(length=LANES, dtype=wp.float32)

# LLVM's default inlining and SLP depth: Warp's defaults (higher inlining, SLP depth 4) left the fused radix-4
# butterfly scalar (1.65 ms per pass over three 256² blocks on one core, against 0.21 ms).
wp.set_module_options({"enable_backward": False, "max_unroll": LANES, "cpu_compiler_flags": "-march=native"})


# ----------------------------------------------------------------------------------------------------------
# CUDA: Warp's tile FFT
# ----------------------------------------------------------------------------------------------------------


def tile_fft_block_dim(n: int) -> int:
  """CUDA threads per row of Warp's tile FFT of N points: N/2 butterflies, at least a warp."""
  return max(32, n // 2)


@functools.cache
def _tile_ifft_rows_kernel(n: int):
  @wp.kernel(enable_backward=False, module="unique")
  def tile_ifft_rows(
    src: wp.array3d(dtype=wp.vec2), dirty: wp.array(dtype=int), group: int, dst: wp.array3d(dtype=wp.vec2)
  ):
    """Inverse FFT of row ``row % N`` of N×N block ``row // N``, skipped where ``dirty[block // group]`` is
    0. Warp's tile FFT is unnormalised. ``src`` may be a transposed (strided) view: the tile load then
    gathers a column."""
    row, _ = wp.tid()
    block = row // n
    if dirty[block // group] == 0:
      return
    tile = wp.tile_load(src[block], shape=(1, n), offset=(row % n, 0))
    wp.tile_ifft(tile)
    wp.tile_store(dst[block], tile, offset=(row % n, 0))

  return tile_ifft_rows


# ----------------------------------------------------------------------------------------------------------
# CPU: column passes over 8-wide vectors
# ----------------------------------------------------------------------------------------------------------


@wp.func
def _twiddle(re: lane_vector, im: lane_vector, wr: float, wi: float):
  """(re + i·im)·(wr + i·wi), lane by lane."""
  return re * wr - im * wi, im * wr + re * wi


@wp.kernel
def _column_ifft_kernel(
  re: wp.array3d(dtype=lane_vector), im: wp.array3d(dtype=lane_vector), twiddle_re: wp.array(dtype=float),
  twiddle_im: wp.array(dtype=float), dirty: wp.array(dtype=int), group: int, n: int, log_n: int,
):
  """In place: the inverse FFT along the rows of block ``b`` (N rows of N/8 vectors), every column at once.
  The rows must hold their inputs in bit-reversed order; the outputs come in natural order. ``twiddle`` is
  e^{+2πij/N} for j < N/2."""
  b = wp.tid()
  if dirty[b // group] == 0:
    return
  width = re.shape[2]
  h = int(1)
  if log_n % 2 == 1:  # an odd number of radix-2 stages: the first on its own (its twiddle is 1)
    for k in range(0, n, 2):
      for c in range(width):
        ar = re[b, k, c]
        ai = im[b, k, c]
        br = re[b, k + 1, c]
        bi = im[b, k + 1, c]
        re[b, k, c] = ar + br
        im[b, k, c] = ai + bi
        re[b, k + 1, c] = ar - br
        im[b, k + 1, c] = ai - bi
    h = 2
  while h < n:
    # Stages of span h and 2h fused. Rows r0 + {0, h, 2h, 3h}: the first stage pairs (0, h) and (2h, 3h)
    # with twiddle e^{iπj/h}, the second (0, 2h) with e^{iπj/2h} and (h, 3h) with i·e^{iπj/2h}.
    stride_1 = n // (2 * h)
    stride_2 = n // (4 * h)
    for k in range(0, n, 4 * h):
      for j in range(h):
        w1r = twiddle_re[j * stride_1]
        w1i = twiddle_im[j * stride_1]
        w2r = twiddle_re[j * stride_2]
        w2i = twiddle_im[j * stride_2]
        r0 = k + j
        r1 = r0 + h
        r2 = r1 + h
        r3 = r2 + h
        for c in range(width):
          t1r, t1i = _twiddle(re[b, r1, c], im[b, r1, c], w1r, w1i)
          t3r, t3i = _twiddle(re[b, r3, c], im[b, r3, c], w1r, w1i)
          x0r = re[b, r0, c]
          x0i = im[b, r0, c]
          x2r = re[b, r2, c]
          x2i = im[b, r2, c]
          u2r, u2i = _twiddle(x2r + t3r, x2i + t3i, w2r, w2i)
          u3r, u3i = _twiddle(x2r - t3r, x2i - t3i, w2r, w2i)
          y0r = x0r + t1r
          y0i = x0i + t1i
          y1r = x0r - t1r
          y1i = x0i - t1i
          re[b, r0, c] = y0r + u2r
          im[b, r0, c] = y0i + u2i
          re[b, r2, c] = y0r - u2r
          im[b, r2, c] = y0i - u2i
          re[b, r1, c] = y1r - u3i  # i·u3 = −u3i + i·u3r
          im[b, r1, c] = y1i + u3r
          re[b, r3, c] = y1r + u3i
          im[b, r3, c] = y1i - u3r
    h = h * 4


SCALAR_SNIPPETS_MACRO = "MJFLOAT_SCALAR_SNIPPETS"
"""A macro that, defined at compile time, makes the native snippets below take their scalar branch, as under
a compiler other than clang (NVRTC): the tests build them so on the CPU to check that branch."""

VECTOR_BRANCH_CPP = f"#if defined(__clang__) && !defined(__CUDA_ARCH__) && !defined({SCALAR_SNIPPETS_MACRO})"
"""The preprocessor test of a native snippet's vector branch; its ``#else`` is the scalar one."""

VECTOR_TYPE_CPP = "typedef float mjf_v8 __attribute__((vector_size(32)));"
"""Clang's 8-float vector type (one AVX2 register), for the native snippets below."""

TRANSPOSE_8X8_CPP = """
mjf_v8 t[8], u[8], w[8];
for (int i = 0; i < 8; i += 2) {  // interleave the floats of row pairs
  t[i] = __builtin_shufflevector(v[i], v[i + 1], 0, 8, 1, 9, 4, 12, 5, 13);
  t[i + 1] = __builtin_shufflevector(v[i], v[i + 1], 2, 10, 3, 11, 6, 14, 7, 15);
}
for (int i = 0; i < 8; i += 4) {  // then their float pairs
  u[i] = __builtin_shufflevector(t[i], t[i + 2], 0, 1, 8, 9, 4, 5, 12, 13);
  u[i + 1] = __builtin_shufflevector(t[i], t[i + 2], 2, 3, 10, 11, 6, 7, 14, 15);
  u[i + 2] = __builtin_shufflevector(t[i + 1], t[i + 3], 0, 1, 8, 9, 4, 5, 12, 13);
  u[i + 3] = __builtin_shufflevector(t[i + 1], t[i + 3], 2, 3, 10, 11, 6, 7, 14, 15);
}
for (int j = 0; j < 4; ++j) {  // then the 128-bit halves: w[j] holds element j of every v
  w[j] = __builtin_shufflevector(u[j], u[j + 4], 0, 1, 2, 3, 8, 9, 10, 11);
  w[j + 4] = __builtin_shufflevector(u[j], u[j + 4], 4, 5, 6, 7, 12, 13, 14, 15);
}
"""
"""C++ statements that transpose the 8×8 floats of ``mjf_v8 v[8]`` into ``w[8]`` (w[j][i] = v[i][j]) with 24
shuffles in three rounds of pairs (the classic AVX 8×8 transpose), for clang's ``__builtin_shufflevector``.
Warp has no lane shuffle: built from extracted elements, the same transpose compiled to one scalar load and
store per float."""

_TRANSPOSE_COLUMNS_CPP = f"""
{VECTOR_BRANCH_CPP}
{VECTOR_TYPE_CPP}
const int row_blocks = dst_re.shape[2];
for (int part = 0; part < 2; ++part) {{
  const wp::array_t<wp::float32>& src = part == 0 ? src_re : src_im;
  const wp::array_t<wp::vec_t<8, wp::float32>>& dst = part == 0 ? dst_re : dst_im;
  for (int rb = 0; rb < row_blocks; ++rb) {{
    mjf_v8 v[8];
    for (int i = 0; i < 8; ++i) __builtin_memcpy(&v[i], &wp::index(src, b, 8 * rb + i, c0), 32);
    {TRANSPOSE_8X8_CPP}
    for (int j = 0; j < 8; ++j) __builtin_memcpy(&wp::index(dst, b, wp::index(bit_reverse, c0 + j), rb), &w[j], 32);
  }}
}}
#else
for (int rb = 0; rb < dst_re.shape[2]; ++rb)
  for (int j = 0; j < 8; ++j) {{
    const int row = wp::index(bit_reverse, c0 + j);
    for (int i = 0; i < 8; ++i) {{
      wp::index(dst_re, b, row, rb).c[i] = wp::index(src_re, b, 8 * rb + i, c0 + j);
      wp::index(dst_im, b, row, rb).c[i] = wp::index(src_im, b, 8 * rb + i, c0 + j);
    }}
  }}
#endif
"""


@wp.func_native(_TRANSPOSE_COLUMNS_CPP)
def _transpose_columns(src_re: wp.array3d(dtype=float), src_im: wp.array3d(dtype=float),
                       bit_reverse: wp.array(dtype=int), b: int, c0: int, dst_re: wp.array3d(dtype=lane_vector),
                       dst_im: wp.array3d(dtype=lane_vector)):
  """dst[b, bit_reverse[c], r] = src[b, r, c] for the 8 columns c0…c0 + 7 and every row r: 8×8 tiles down
  the columns, each loaded as 8 vectors, transposed in registers (``TRANSPOSE_8X8_CPP``) and stored as 8
  vectors; scalar where the compiler is not clang (NVRTC)."""
  ...


@wp.kernel
def _transpose_kernel(
  src_re: wp.array3d(dtype=float), src_im: wp.array3d(dtype=float), bit_reverse: wp.array(dtype=int),
  dirty: wp.array(dtype=int), group: int,
  dst_re: wp.array3d(dtype=lane_vector), dst_im: wp.array3d(dtype=lane_vector),
):
  """dst[b, bit_reverse[c], r] = src[b, r, c], 8 columns per thread (``_transpose_columns``). Down the
  columns, so that each thread's stores run along 8 rows of the output, not across all of them: on one core,
  0.12 against 0.24 ms for three 256² blocks (the rows gathered lane by lane, 8 rows per thread, before;
  the same order with the register transpose 0.21 ms)."""
  b, strip = wp.tid()
  if dirty[b // group] == 0:
    return
  _transpose_columns(src_re, src_im, bit_reverse, b, strip * LANES, dst_re, dst_im)


@wp.kernel
def _low_pass_kernel(
  src_re: wp.array3d(dtype=lane_vector), src_im: wp.array3d(dtype=lane_vector), src_row: wp.array(dtype=int),
  src_n: int, weight: wp.array3d(dtype=lane_vector), dirty: wp.array(dtype=int), fields: int, count: int,
  dst_row: wp.array(dtype=int), dst_re: wp.array3d(dtype=lane_vector), dst_im: wp.array3d(dtype=lane_vector),
):
  """Row k_x of destination block b = (s·count + q)·fields + f: source block s·fields + f's cells at the
  destination's wavenumbers (indices −n/2…n/2 − 1, whose columns are two runs of whole vectors in the
  source's row) times weight[q], lane by lane."""
  b, kx = wp.tid()
  per_snapshot = count * fields
  s = b / per_snapshot
  if dirty[s] == 0:
    return
  q = (b - s * per_snapshot) / fields
  source = s * fields + b % fields
  n = dst_re.shape[1]
  width = n / LANES
  source_kx = kx
  if kx >= n / 2:
    source_kx = kx + src_n - n
  row = src_row[source_kx]
  out = dst_row[kx]
  skip = (src_n - n) / LANES  # the source's vectors between the two runs
  for v in range(width):
    sv = v
    if v >= width / 2:
      sv = v + skip
    w = weight[q, kx, v]
    dst_re[b, out, v] = wp.cw_mul(src_re[source, row, sv], w)
    dst_im[b, out, v] = wp.cw_mul(src_im[source, row, sv], w)


# ----------------------------------------------------------------------------------------------------------
# The transform
# ----------------------------------------------------------------------------------------------------------


def storage_floats(blocks: int, n: int) -> int:
  """Floats of ``InverseFFT2``'s ``storage`` that its inputs take (both layouts: a complex cell each)."""
  return 2 * blocks * n * n


def typed_view(owner: wp.array, offset_bytes: int, dtype, shape: tuple, strides_bytes: tuple | None = None):
  """A ``dtype`` view of ``shape`` into ``owner``'s memory (contiguous, or with ``strides_bytes``), which the
  view keeps alive."""
  view = wp.array(ptr=owner.ptr + offset_bytes, dtype=dtype, shape=shape, strides=strides_bytes,
                  device=owner.device)
  view._owner = owner  # noqa: SLF001 -- a view made from a pointer does not hold its memory
  return view


def _float_view(owner: wp.array, offset_bytes: int, shape: tuple, strides_bytes: tuple):
  """A float32 ``typed_view``."""
  return typed_view(owner, offset_bytes, wp.float32, shape, strides_bytes)


def bit_reversal(n: int) -> np.ndarray:
  """The bit-reversal permutation of 0…N−1 (N a power of two), int32."""
  bits = int(math.log2(n))
  index = np.arange(n)
  out = np.zeros(n, dtype=np.int64)
  for bit in range(bits):
    out |= ((index >> bit) & 1) << (bits - 1 - bit)
  return out.astype(np.int32)


class InverseFFT2:
  """Unnormalised inverse 2-D FFTs of ``blocks`` complex N×N blocks on ``device``, transposed on output.

  Write the spectra into ``in_re``/``in_im``, run ``launches``, and read the fields from ``out_re``/``out_im``.
  ``tile_fft`` picks Warp's tile FFT (the default on CUDA) or the vector passes (the default on the CPU).

  Attributes:
    n: N, a power of two ≥ 8.
    in_re, in_im: float32 (blocks·N, N) arrays taking the real and imaginary parts of the spectra: the cell
      (k_x, k_y) of block b at row ``b·N + in_row[k_x]``, column k_y (wavenumber indices 0…N−1).
    in_row: int32 (N,): where the row of each k_x goes (the bit reversal for the vector passes, the identity
      for the tile FFT).
    in_cell: (re, im, stride) in floats: the real part of input cell e = row·N + column (rows as ``in_re``'s)
      lies at float re + e·stride of the storage, its imaginary part at im + e·stride. With ``storage``, the
      flat float32 array that the inputs were placed in from float ``offset`` on (``storage_floats`` of them),
      a kernel can fill the inputs of several transforms of different sizes through one array.
    in_lanes: the vector layout's ``in_re`` and ``in_im`` as (blocks·N, N/8) arrays of ``lane_vector``
      (absent with ``tile_fft``).
    out_re, out_im: float32 (blocks·N, N) arrays of the result: sample (x, y) of block b at row b·N + y,
      column x.
    stages: names of the launches, in order.
  """

  def __init__(self, blocks: int, n: int, device, tile_fft: bool | None = None, storage: wp.array | None = None,
               offset: int = 0):
    device = wp.get_device(device)
    if n < LANES or n & (n - 1):
      raise ValueError(f"the FFT size must be a power of two ≥ {LANES}, got {n}")
    self.n, self.blocks, self.device = n, blocks, device
    self.tile_fft = device.is_cuda if tile_fft is None else tile_fft
    cells = blocks * n * n

    def placed(dtype, shape, first_float):  # an input array of its own, or a view into ``storage``
      if storage is None:
        return wp.zeros(shape, dtype=dtype, device=device)
      return typed_view(storage, 4 * (offset + first_float), dtype, shape)

    if self.tile_fft:
      self._spec = placed(wp.vec2, (blocks, n, n), 0)
      self.in_cell = (offset, offset + 1, 2)
      self._scratch = wp.zeros((blocks, n, n), dtype=wp.vec2, device=device)
      rows, strides = (blocks * n, n), (8 * n, 8)  # a complex (re, im) float32 pair per cell
      self.in_re = _float_view(self._spec, 0, rows, strides)
      self.in_im = _float_view(self._spec, 4, rows, strides)
      self.out_re, self.out_im = self.in_re, self.in_im
      self.in_row = wp.array(np.arange(n, dtype=np.int32), device=device)
      self.stages = ("rows over k_y", "rows over k_x (transposed view)")
    else:
      shape = (blocks, n, n // LANES)
      self._re = placed(lane_vector, shape, 0)
      self._im = placed(lane_vector, shape, cells)
      self.in_cell = (offset, offset + cells, 1)
      self._re_t, self._im_t = wp.zeros_like(self._re), wp.zeros_like(self._im)
      self._re_cells = _float_view(self._re, 0, (blocks, n, n), (4 * n * n, 4 * n, 4))  # what the transpose reads
      self._im_cells = _float_view(self._im, 0, (blocks, n, n), (4 * n * n, 4 * n, 4))
      rows, strides = (blocks * n, n), (4 * n, 4)
      self.in_re, self.in_im = _float_view(self._re, 0, rows, strides), _float_view(self._im, 0, rows, strides)
      self.in_lanes = (typed_view(self._re, 0, lane_vector, (blocks * n, n // LANES)),
                       typed_view(self._im, 0, lane_vector, (blocks * n, n // LANES)))
      self.out_re, self.out_im = _float_view(self._re_t, 0, rows, strides), _float_view(self._im_t, 0, rows, strides)
      self.in_row = wp.array(bit_reversal(n), device=device)
      angle = 2.0 * np.pi * np.arange(n // 2) / n  # float64, then rounded once
      self._twiddle_re = wp.array(np.cos(angle).astype(np.float32), device=device)
      self._twiddle_im = wp.array(np.sin(angle).astype(np.float32), device=device)
      self.stages = ("columns over k_x", "transpose", "columns over k_y")

  def low_pass_from(self, source: "InverseFFT2", weight: wp.array, fields: int, count: int, dirty: wp.array,
                    record_cmd: bool = False):
    """Fills this transform's inputs from ``source``'s, a finer one's (run it before ``source``'s own launches,
    which transform in place): block (s·count + q)·fields + f takes source block s·fields + f's wavenumbers
    −n/2…n/2 − 1 on both axes (n this transform's size), each times weight[q] (float32, (count, n, n)), for
    the s with ``dirty[s]`` non-zero. The Nyquist row and column take the source's cells at −n/2, so their
    weight should be 0. Both transforms must use the vector passes (not ``tile_fft``)."""
    if self.tile_fft or source.tile_fft:
      raise ValueError("low_pass_from needs the vector layout on both transforms")
    lanes = typed_view(weight, 0, lane_vector, (count, self.n, self.n // LANES))
    return wp.launch(_low_pass_kernel, dim=(self.blocks, self.n),
                     inputs=[source._re, source._im, source.in_row, source.n, lanes, dirty, fields, count,
                             self.in_row],
                     outputs=[self._re, self._im], device=self.device, record_cmd=record_cmd)

  def launches(self, dirty: wp.array, group: int = 1, record_cmd: bool = False) -> list:
    """Runs the transform (or, with ``record_cmd``, returns its recorded launches) of the blocks b with
    ``dirty[b // group]`` non-zero; the others are left as they are."""
    n, dev = self.n, self.device
    if self.tile_fft:
      rows = _tile_ifft_rows_kernel(n)
      block_dim = tile_fft_block_dim(n) if dev.is_cuda else 1
      return [
        wp.launch_tiled(rows, dim=[self.blocks * n, 1], inputs=[self._spec, dirty, group, self._scratch],
                        block_dim=block_dim, device=dev, record_cmd=record_cmd),
        wp.launch_tiled(rows, dim=[self.blocks * n, 1],
                        inputs=[self._scratch.transpose((0, 2, 1)), dirty, group, self._spec],
                        block_dim=block_dim, device=dev, record_cmd=record_cmd),
      ]
    log_n = int(math.log2(n))
    twiddles = [self._twiddle_re, self._twiddle_im]
    return [
      wp.launch(_column_ifft_kernel, dim=self.blocks,
                inputs=[self._re, self._im, *twiddles, dirty, group, n, log_n], device=dev, record_cmd=record_cmd),
      wp.launch(_transpose_kernel, dim=(self.blocks, n // LANES),
                inputs=[self._re_cells, self._im_cells, self.in_row, dirty, group, self._re_t, self._im_t],
                device=dev, record_cmd=record_cmd),
      wp.launch(_column_ifft_kernel, dim=self.blocks,
                inputs=[self._re_t, self._im_t, *twiddles, dirty, group, n, log_n], device=dev, record_cmd=record_cmd),
    ]
