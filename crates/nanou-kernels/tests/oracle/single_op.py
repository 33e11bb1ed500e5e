"""Builds one-op int8 TFLite models and records what the reference kernels compute.

Each case is run by LiteRT with `OpResolverType.BUILTIN_REF` (the reference kernels) and by
TFLM (the MCU reference). Writes a JSON list of cases to the path given as argv[1]; the Rust
test `tests/single_op_oracle.rs` replays every case through nanou-kernels and compares.
"""
import json
import sys

import flatbuffers
import numpy as np
from ai_edge_litert import schema_py_generated as fb
from ai_edge_litert.interpreter import Interpreter, OpResolverType
from tflite_micro.python.tflite_micro import runtime as tflm

RNG = np.random.default_rng(20261212)
TYPES = {np.int8: fb.TensorType.INT8, np.int32: fb.TensorType.INT32, np.float32: fb.TensorType.FLOAT32}


class Graph:
    """A one-subgraph model under construction."""

    def __init__(self):
        self.tensors, self.buffers, self.inputs = [], [fb.BufferT()], []

    def tensor(self, shape, dtype, scale=None, zp=None, data=None, axis=0):
        t = fb.TensorT()
        t.shape = list(shape)
        t.type = TYPES[dtype]
        t.name = f"t{len(self.tensors)}".encode()
        if scale is not None:
            q = fb.QuantizationParametersT()
            q.scale = [float(s) for s in np.atleast_1d(scale)]
            q.zeroPoint = [int(z) for z in np.atleast_1d(zp if zp is not None else 0)] * (1 if np.ndim(zp) else len(q.scale))
            q.quantizedDimension = axis
            t.quantization = q
        t.buffer = 0
        if data is not None:
            b = fb.BufferT()
            b.data = list(np.asarray(data, dtype=dtype).tobytes())
            self.buffers.append(b)
            t.buffer = len(self.buffers) - 1
        self.tensors.append(t)
        return len(self.tensors) - 1

    def build(self, op_code, inputs, outputs, options_type=0, options=None, graph_inputs=None):
        code = fb.OperatorCodeT()
        code.builtinCode = op_code
        code.deprecatedBuiltinCode = min(op_code, 127)
        code.version = 1
        op = fb.OperatorT()
        op.opcodeIndex = 0
        op.inputs, op.outputs = list(inputs), list(outputs)
        op.builtinOptionsType, op.builtinOptions = options_type, options
        sg = fb.SubGraphT()
        sg.tensors, sg.operators = self.tensors, [op]
        sg.inputs = list(graph_inputs if graph_inputs is not None else inputs[:1])
        sg.outputs = list(outputs)
        m = fb.ModelT()
        m.version, m.operatorCodes, m.subgraphs, m.buffers = 3, [code], [sg], self.buffers
        b = flatbuffers.Builder(1024)
        b.Finish(m.Pack(b), file_identifier=b"TFL3")
        return bytes(b.Output())


def run(model, inputs):
    """Runs `model` on `inputs` with LiteRT BUILTIN_REF and TFLM; returns both outputs."""
    lite = Interpreter(model_content=model, experimental_op_resolver_type=OpResolverType.BUILTIN_REF)
    lite.allocate_tensors()
    for d, x in zip(lite.get_input_details(), inputs):
        lite.set_tensor(d["index"], x)
    lite.invoke()
    lite_out = lite.get_tensor(lite.get_output_details()[0]["index"])
    micro = tflm.Interpreter.from_bytes(model)
    for i, x in enumerate(inputs):
        micro.set_input(x, i)
    micro.invoke()
    return lite_out, micro.get_output(0)


def i8(shape):
    return RNG.integers(-128, 128, size=shape, dtype=np.int8)


def record(cases, kind, params, inputs, outs):
    lite, micro = outs
    cases.append({
        "kind": kind, **params,
        "inputs": [np.asarray(x).flatten().tolist() for x in inputs],
        "litert": np.asarray(lite).flatten().tolist(),
        "tflm": np.asarray(micro).flatten().tolist(),
    })


def padding_code(p):
    return fb.Padding.SAME if p == "same" else fb.Padding.VALID


ACT = {"none": 0, "relu": 1, "relu_n1_to_1": 2, "relu6": 3}


def conv_cases(cases, depthwise):
    specs = [
        # (in n,h,w,c), (kh,kw), out_c or mult, stride, dilation, padding, act
        ((1, 6, 8, 3), (3, 3), 4, (1, 1), (1, 1), "same", "relu"),
        ((1, 6, 8, 3), (3, 3), 2, (2, 2), (1, 1), "same", "none"),
        ((1, 7, 5, 4), (3, 2), 3, (2, 1), (1, 1), "valid", "relu6"),
        ((2, 5, 6, 2), (1, 1), 5, (1, 1), (1, 1), "valid", "none"),
        ((1, 9, 9, 2), (3, 3), 2, (1, 1), (2, 2), "same", "relu_n1_to_1"),
        ((1, 4, 4, 8), (4, 4), 3, (1, 1), (1, 1), "same", "none"),
        # The pointwise / 3×3-depthwise fast paths (conv: out_c; depthwise: multiplier 1).
        ((1, 6, 7, 3), (1, 1), 4, (1, 1), (1, 1), "same", "relu"),
        ((1, 5, 4, 16), (1, 1), 8, (1, 1), (1, 1), "valid", "none"),
        ((2, 3, 5, 8), (1, 1), 16, (1, 1), (1, 1), "same", "relu6"),
        ((1, 6, 5, 4), (1, 1), 1, (1, 1), (1, 1), "same", "none"),
        ((1, 5, 7, 5), (1, 1), 8, (1, 1), (1, 1), "same", "relu"),
        ((1, 3, 11, 16), (3, 3), 1, (1, 1), (1, 1), "same", "relu"),
        ((1, 6, 7, 3), (3, 3), 1, (1, 1), (1, 1), "same", "relu"),
        ((2, 5, 4, 16), (3, 3), 1, (1, 1), (1, 1), "same", "none"),
        ((1, 4, 6, 8), (3, 3), 1, (1, 1), (1, 1), "valid", "relu6"),
        # Every depth the 3×3 fast path is built for (1, 2, 3, 4, 8, 16, 32) and one it is not,
        # odd widths, borders on every side; and the pointwise depth pairs the fixed-depth and
        # SIMD paths take that the cases above leave out.
        ((1, 5, 9, 1), (3, 3), 1, (1, 1), (1, 1), "same", "relu"),
        ((1, 4, 13, 2), (3, 3), 1, (1, 1), (1, 1), "same", "none"),
        ((2, 3, 7, 4), (3, 3), 1, (1, 1), (1, 1), "same", "relu6"),
        ((1, 3, 5, 32), (3, 3), 1, (1, 1), (1, 1), "same", "relu"),
        ((1, 5, 9, 5), (3, 3), 1, (1, 1), (1, 1), "same", "none"),
        ((1, 5, 6, 2), (1, 1), 4, (1, 1), (1, 1), "same", "relu"),
        ((1, 4, 7, 4), (1, 1), 8, (1, 1), (1, 1), "same", "relu"),
        ((1, 5, 5, 8), (1, 1), 4, (1, 1), (1, 1), "same", "none"),
        ((1, 3, 9, 16), (1, 1), 4, (1, 1), (1, 1), "same", "relu"),
        ((1, 4, 6, 16), (1, 1), 16, (1, 1), (1, 1), "same", "relu6"),
        ((1, 6, 5, 8), (1, 1), 1, (1, 1), (1, 1), "same", "none"),
        ((1, 5, 7, 3), (1, 1), 8, (1, 1), (1, 1), "same", "relu"),
    ]
    for shape, (kh, kw), co, stride, dil, pad, act in specs:
        n, h, w, c = shape
        g = Graph()
        s_in, zp_in = float(RNG.uniform(0.01, 0.1)), int(RNG.integers(-20, 20))
        s_out, zp_out = float(RNG.uniform(0.02, 0.3)), int(RNG.integers(-20, 20))
        out_c = c * co if depthwise else co
        w_shape = (1, kh, kw, out_c) if depthwise else (out_c, kh, kw, c)
        w_scales = RNG.uniform(0.002, 0.02, size=out_c).astype(np.float32)
        weights = RNG.integers(-127, 128, size=w_shape, dtype=np.int8)
        bias = RNG.integers(-3000, 3000, size=out_c, dtype=np.int32)
        x = g.tensor(shape, np.int8, s_in, zp_in)
        wt = g.tensor(w_shape, np.int8, w_scales, np.zeros(out_c, np.int64), weights, axis=3 if depthwise else 0)
        bt = g.tensor((out_c,), np.int32, (s_in * w_scales.astype(np.float64)).astype(np.float32), np.zeros(out_c, np.int64), bias)
        def out_size(i, k, s, d):
            e = (k - 1) * d + 1
            return -(-i // s) if pad == "same" else (i - e) // s + 1
        oh, ow = out_size(h, kh, stride[0], dil[0]), out_size(w, kw, stride[1], dil[1])
        y = g.tensor((n, oh, ow, out_c), np.int8, s_out, zp_out)
        if depthwise:
            o = fb.DepthwiseConv2DOptionsT()
            o.depthMultiplier = co
            kind, otype, code = "depthwise", fb.BuiltinOptions.DepthwiseConv2DOptions, fb.BuiltinOperator.DEPTHWISE_CONV_2D
        else:
            o = fb.Conv2DOptionsT()
            kind, otype, code = "conv", fb.BuiltinOptions.Conv2DOptions, fb.BuiltinOperator.CONV_2D
        o.padding, o.strideH, o.strideW = padding_code(pad), stride[0], stride[1]
        o.dilationHFactor, o.dilationWFactor, o.fusedActivationFunction = dil[0], dil[1], ACT[act]
        model = g.build(code, [x, wt, bt], [y], otype, o)
        inp = i8(shape)
        params = dict(in_shape=shape, out_shape=(n, oh, ow, out_c), w_shape=w_shape, kernel=(kh, kw),
                      stride=stride, dilation=dil, padding=pad, act=act, mult=co,
                      in_q=(s_in, zp_in), out_q=(s_out, zp_out), w_scales=w_scales.tolist(),
                      weights=weights.flatten().tolist(), bias=bias.tolist())
        record(cases, kind, params, [inp], run(model, [inp]))


def pool_cases(cases):
    specs = [("max", (1, 6, 8, 3), (2, 2), (2, 2), "valid", "none"),
             ("max", (1, 15, 20, 4), (3, 2), (3, 2), "valid", "relu"),
             ("max", (1, 5, 7, 2), (3, 3), (2, 2), "same", "none"),
             ("avg", (1, 5, 7, 3), (3, 3), (2, 2), "same", "none"),
             ("avg", (2, 6, 6, 2), (2, 3), (1, 2), "same", "relu6"),
             ("avg", (1, 4, 9, 5), (4, 2), (1, 3), "valid", "none")]
    for kind, shape, (kh, kw), (sh, sw), pad, act in specs:
        n, h, w, c = shape
        g = Graph()
        s, zp = float(RNG.uniform(0.02, 0.1)), int(RNG.integers(-10, 10))
        oh = -(-h // sh) if pad == "same" else (h - kh) // sh + 1
        ow = -(-w // sw) if pad == "same" else (w - kw) // sw + 1
        x = g.tensor(shape, np.int8, s, zp)
        y = g.tensor((n, oh, ow, c), np.int8, s, zp)
        o = fb.Pool2DOptionsT()
        o.padding, o.strideH, o.strideW, o.filterHeight, o.filterWidth = padding_code(pad), sh, sw, kh, kw
        o.fusedActivationFunction = ACT[act]
        code = fb.BuiltinOperator.MAX_POOL_2D if kind == "max" else fb.BuiltinOperator.AVERAGE_POOL_2D
        model = g.build(code, [x], [y], fb.BuiltinOptions.Pool2DOptions, o)
        inp = i8(shape)
        record(cases, kind + "_pool", dict(in_shape=shape, out_shape=(n, oh, ow, c), kernel=(kh, kw), stride=(sh, sw),
                                           padding=pad, act=act, in_q=(s, zp), out_q=(s, zp)), [inp], run(model, [inp]))


def resize_cases(cases):
    for (h, w), (oh, ow) in [((5, 10), (15, 20)), ((3, 5), (5, 12)), ((7, 6), (3, 4)), ((1, 4), (3, 9)), ((4, 4), (1, 7))]:
        for align, half in [(False, False), (False, True), (True, False)]:
            g = Graph()
            x = g.tensor((1, h, w, 2), np.int8, 0.05, 3)
            size = g.tensor((2,), np.int32, data=np.array([oh, ow], np.int32))
            y = g.tensor((1, oh, ow, 2), np.int8, 0.05, 3)
            o = fb.ResizeNearestNeighborOptionsT()
            o.alignCorners, o.halfPixelCenters = align, half
            model = g.build(fb.BuiltinOperator.RESIZE_NEAREST_NEIGHBOR, [x, size], [y],
                            fb.BuiltinOptions.ResizeNearestNeighborOptions, o)
            inp = i8((1, h, w, 2))
            record(cases, "resize", dict(in_shape=(1, h, w, 2), out_shape=(1, oh, ow, 2), align_corners=align,
                                         half_pixel_centers=half), [inp], run(model, [inp]))


def elementwise_cases(cases):
    all_i8 = np.arange(-128, 128, dtype=np.int8).reshape(1, 1, 1, 256)
    random_scales = [(float(np.exp(RNG.uniform(np.log(0.002), np.log(0.5)))), int(RNG.integers(-128, 128))) for _ in range(15)]
    for s_in, zp in [(0.0625, 0), (0.1, 10), (0.037, -45), (0.5, 3), (0.0071, -128)] + random_scales:
        g = Graph()
        x = g.tensor((1, 1, 1, 256), np.int8, s_in, zp)
        y = g.tensor((1, 1, 1, 256), np.int8, 1 / 256, -128)
        model = g.build(fb.BuiltinOperator.LOGISTIC, [x], [y])
        record(cases, "logistic", dict(in_q=(s_in, zp)), [all_i8], run(model, [all_i8]))
    for s_in, zp, beta, depth in [(0.0625, 0, 1.0, 10), (0.1, 5, 1.0, 7), (0.03, -20, 2.0, 16), (0.5, 0, 0.5, 3)]:
        g = Graph()
        x = g.tensor((2, depth), np.int8, s_in, zp)
        y = g.tensor((2, depth), np.int8, 1 / 256, -128)
        o = fb.SoftmaxOptionsT()
        o.beta = beta
        model = g.build(fb.BuiltinOperator.SOFTMAX, [x], [y], fb.BuiltinOptions.SoftmaxOptions, o)
        inp = i8((2, depth))
        record(cases, "softmax", dict(in_q=(s_in, zp), beta=beta, depth=depth), [inp], run(model, [inp]))
    for s1, z1, s2, z2, so, zo, sh1, sh2, act in [
            (0.05, 3, 0.05, 3, 0.1, -2, (1, 3, 4, 5), (1, 3, 4, 5), "none"),
            (0.02, -10, 0.07, 5, 0.08, 0, (1, 3, 4, 5), (1, 1, 1, 5), "relu"),
            (0.3, 0, 0.01, -100, 0.05, 7, (1, 1, 1, 1), (2, 2, 3, 2), "none"),
            (0.04, 1, 0.04, -1, 0.02, -128, (1, 3, 1, 2), (1, 1, 4, 2), "relu6")]:
        g = Graph()
        a = g.tensor(sh1, np.int8, s1, z1)
        b = g.tensor(sh2, np.int8, s2, z2)
        osh = tuple(max(p, q) for p, q in zip(sh1, sh2))
        y = g.tensor(osh, np.int8, so, zo)
        o = fb.AddOptionsT()
        o.fusedActivationFunction = ACT[act]
        model = g.build(fb.BuiltinOperator.ADD, [a, b], [y], fb.BuiltinOptions.AddOptions, o, graph_inputs=[a, b])
        ia, ib = i8(sh1), i8(sh2)
        record(cases, "add", dict(in_shape=sh1, in2_shape=sh2, out_shape=osh, in_q=(s1, z1), in2_q=(s2, z2),
                                  out_q=(so, zo), act=act), [ia, ib], run(model, [ia, ib]))


def fc_cases(cases):
    for batches, depth, units, per_channel, act in [(1, 16, 4, False, "none"), (3, 7, 5, False, "relu"), (2, 12, 6, True, "none")]:
        g = Graph()
        s_in, zp_in = float(RNG.uniform(0.01, 0.1)), int(RNG.integers(-20, 20))
        s_out, zp_out = float(RNG.uniform(0.05, 0.3)), int(RNG.integers(-20, 20))
        w_scales = RNG.uniform(0.002, 0.02, size=units if per_channel else 1).astype(np.float32)
        weights = RNG.integers(-127, 128, size=(units, depth), dtype=np.int8)
        bias = RNG.integers(-3000, 3000, size=units, dtype=np.int32)
        x = g.tensor((batches, depth), np.int8, s_in, zp_in)
        wt = g.tensor((units, depth), np.int8, w_scales, np.zeros(len(w_scales), np.int64), weights, axis=0)
        bt = g.tensor((units,), np.int32, (s_in * w_scales.astype(np.float64)).astype(np.float32), np.zeros(len(w_scales), np.int64), bias)
        y = g.tensor((batches, units), np.int8, s_out, zp_out)
        o = fb.FullyConnectedOptionsT()
        o.fusedActivationFunction = ACT[act]
        model = g.build(fb.BuiltinOperator.FULLY_CONNECTED, [x, wt, bt], [y], fb.BuiltinOptions.FullyConnectedOptions, o)
        inp = i8((batches, depth))
        record(cases, "fc", dict(depth=depth, act=act, in_q=(s_in, zp_in), out_q=(s_out, zp_out),
                                 w_scales=w_scales.tolist(), weights=weights.flatten().tolist(), bias=bias.tolist()),
               [inp], run(model, [inp]))


def layout_cases(cases):
    # CONCATENATION along channels (TFLite int8 requires equal quantization).
    g = Graph()
    a = g.tensor((1, 3, 4, 2), np.int8, 0.05, 1)
    b = g.tensor((1, 3, 4, 3), np.int8, 0.05, 1)
    y = g.tensor((1, 3, 4, 5), np.int8, 0.05, 1)
    o = fb.ConcatenationOptionsT()
    o.axis = 3
    model = g.build(fb.BuiltinOperator.CONCATENATION, [a, b], [y], fb.BuiltinOptions.ConcatenationOptions, o, graph_inputs=[a, b])
    ia, ib = i8((1, 3, 4, 2)), i8((1, 3, 4, 3))
    record(cases, "concat", dict(in_shape=(1, 3, 4, 2), in2_shape=(1, 3, 4, 3), out_shape=(1, 3, 4, 5), in_q=(0.05, 1)),
           [ia, ib], run(model, [ia, ib]))
    # PAD with the output zero point.
    g = Graph()
    x = g.tensor((1, 3, 4, 2), np.int8, 0.05, -7)
    pads = g.tensor((4, 2), np.int32, data=np.array([[0, 0], [1, 2], [0, 1], [1, 0]], np.int32))
    y = g.tensor((1, 6, 5, 3), np.int8, 0.05, -7)
    model = g.build(fb.BuiltinOperator.PAD, [x, pads], [y])
    inp = i8((1, 3, 4, 2))
    record(cases, "pad", dict(in_shape=(1, 3, 4, 2), out_shape=(1, 6, 5, 3), before=(0, 1, 0, 1), after=(0, 2, 1, 0),
                              in_q=(0.05, -7)), [inp], run(model, [inp]))
    # QUANTIZE float → int8 and int8 → int8, DEQUANTIZE.
    g = Graph()
    x = g.tensor((1, 64), np.float32)
    y = g.tensor((1, 64), np.int8, 1 / 127.5, 0)
    model = g.build(fb.BuiltinOperator.QUANTIZE, [x], [y])
    f = np.concatenate([np.linspace(-1.2, 1.2, 60), [0.5 / 127.5, -0.5 / 127.5, 1.0, -1.0]]).astype(np.float32).reshape(1, 64)
    record(cases, "quantize", dict(out_q=(1 / 127.5, 0)), [f], run(model, [f]))
    for s_in, zp_in, s_out, zp_out in [(0.05, 3, 0.1, -4), (0.1, -2, 0.03, 10)]:
        g = Graph()
        x = g.tensor((1, 256), np.int8, s_in, zp_in)
        y = g.tensor((1, 256), np.int8, s_out, zp_out)
        model = g.build(fb.BuiltinOperator.QUANTIZE, [x], [y])
        inp = np.arange(-128, 128, dtype=np.int8).reshape(1, 256)
        record(cases, "requantize", dict(in_q=(s_in, zp_in), out_q=(s_out, zp_out)), [inp], run(model, [inp]))
    g = Graph()
    x = g.tensor((1, 256), np.int8, 0.0371, -5)
    y = g.tensor((1, 256), np.float32)
    model = g.build(fb.BuiltinOperator.DEQUANTIZE, [x], [y])
    inp = np.arange(-128, 128, dtype=np.int8).reshape(1, 256)
    record(cases, "dequantize", dict(in_q=(0.0371, -5)), [inp], run(model, [inp]))


def main():
    cases = []
    conv_cases(cases, depthwise=False)
    conv_cases(cases, depthwise=True)
    pool_cases(cases)
    resize_cases(cases)
    elementwise_cases(cases)
    fc_cases(cases)
    layout_cases(cases)
    with open(sys.argv[1], "w") as f:
        json.dump(cases, f)


if __name__ == "__main__":
    main()
