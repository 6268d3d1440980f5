// Frames of a stream, decoded as essgraph-client decodes them (docs/wire_format.md "Frame encodings"):
// Draco point clouds in the topology's vertex order, then the placement (yaw about +Y, floor translation).
// SEQUENTIAL_POINT_CLOUD frames hold float positions; TEMPORAL_GRID frames hold integers q on the
// stream's grid (positions q * grid_step_m), as a keyframe or a first- or second-order delta against the
// previous frames: q_t = r + q_{t-1}, or q_t = r + 2 q_{t-1} - q_{t-2}.
export const TEMPORAL_GRID = 3;

export class FrameDecoder {
  constructor(draco, header) {
    this.draco = draco;
    this.decoder = new draco.Decoder();
    this.n = header.vertexCount;
    this.grid = header.encoding && header.encoding.encoding === TEMPORAL_GRID;
    this.step = header.gridStepM;
    this.prev = null;   // q of the previous frame (Int32Array)
    this.prev2 = null;  // and the one before
  }

  /// The attribute's values for every point, as Int32Array (grid) or Float32Array.
  attribute(bytes) {
    const d = this.draco;
    const pc = new d.PointCloud();
    try {
      const status = this.decoder.DecodeArrayToPointCloud(bytes, bytes.length, pc);
      if (!status.ok()) throw new Error('Draco: ' + status.error_msg());
      if (pc.num_points() !== this.n) throw new Error(`Draco: ${pc.num_points()} points, the header says ${this.n}`);
      const attr = this.decoder.GetAttribute(pc, 0);
      const count = this.n * 3;
      const ptr = d._malloc(count * 4);
      try {
        const type = this.grid ? d.DT_INT32 : d.DT_FLOAT32;
        if (!this.decoder.GetAttributeDataArrayForAllPoints(pc, attr, type, count * 4, ptr))
          throw new Error('Draco: the attribute cannot be read as ' + (this.grid ? 'int32' : 'float32'));
        return this.grid ? new Int32Array(d.HEAP32.buffer, ptr, count).slice()
                         : new Float32Array(d.HEAPF32.buffer, ptr, count).slice();
      } finally {
        d._free(ptr);
      }
    } finally {
      d.destroy(pc);
    }
  }

  /// World positions of a frame (Float32Array, x y z per vertex).
  decode(frame) {
    let local;
    if (this.grid) {
      const r = this.attribute(frame.draco);
      let q;
      if (frame.keyframe) {
        q = r;
      } else if ((frame.deltaOrder ?? 0) <= 1) {
        if (!this.prev) throw new Error(`frame ${frame.index}: a delta before any keyframe`);
        q = new Int32Array(r.length);
        for (let i = 0; i < r.length; ++i) q[i] = r[i] + this.prev[i];
      } else if (frame.deltaOrder === 2) {
        if (!this.prev2) throw new Error(`frame ${frame.index}: a second-order delta with one frame before it`);
        q = new Int32Array(r.length);
        for (let i = 0; i < r.length; ++i) q[i] = r[i] + 2 * this.prev[i] - this.prev2[i];
      } else {
        throw new Error(`frame ${frame.index}: delta order ${frame.deltaOrder}`);
      }
      this.prev2 = frame.keyframe ? null : this.prev;
      this.prev = q;
      local = new Float32Array(q.length);
      for (let i = 0; i < q.length; ++i) local[i] = q[i] * this.step;
    } else {
      local = this.attribute(frame.draco);
    }
    const p = frame.placement || { yawRad: 0, xM: 0, zM: 0 };
    const c = Math.cos(p.yawRad || 0), s = Math.sin(p.yawRad || 0), tx = p.xM || 0, tz = p.zM || 0;
    const world = new Float32Array(local.length);
    for (let i = 0; i < local.length; i += 3) {
      const x = local[i], z = local[i + 2];
      world[i] = c * x + s * z + tx;
      world[i + 1] = local[i + 1];
      world[i + 2] = -s * x + c * z + tz;
    }
    return world;
  }
}
