// gRPC-Web over fetch: one length-prefixed protobuf message in the request body, length-prefixed
// messages back as they arrive, the status in a final trailer frame (flag 0x80). The same calls work
// against essgraph-web (the local gateway) and against Envoy's grpc_web filter (deploy/).
export class GrpcWebError extends Error {
  constructor(code, message) {
    super(`${GRPC_CODES[code] ?? code}: ${message}`);
    this.code = code;
    this.grpcMessage = message;
  }
}

export const GRPC_CODES = ['OK', 'CANCELLED', 'UNKNOWN', 'INVALID_ARGUMENT', 'DEADLINE_EXCEEDED', 'NOT_FOUND',
  'ALREADY_EXISTS', 'PERMISSION_DENIED', 'RESOURCE_EXHAUSTED', 'FAILED_PRECONDITION', 'ABORTED', 'OUT_OF_RANGE',
  'UNIMPLEMENTED', 'INTERNAL', 'UNAVAILABLE', 'DATA_LOSS', 'UNAUTHENTICATED'];

function frame(bytes) {
  const out = new Uint8Array(5 + bytes.length);
  new DataView(out.buffer).setUint32(1, bytes.length);
  out.set(bytes, 5);
  return out;
}

function percentDecoded(s) {
  try {
    return decodeURIComponent(s);
  } catch {
    return s;
  }
}

function parseTrailers(bytes) {
  const text = new TextDecoder().decode(bytes);
  const t = {};
  for (const line of text.split('\r\n')) {
    const i = line.indexOf(':');
    if (i > 0) t[line.slice(0, i).trim().toLowerCase()] = line.slice(i + 1).trim();
  }
  return t;
}

/// Calls `method` ("/essgraph.v1.EssGraph/Synthesize") with the encoded request; `onMessage(bytes)` gets
/// every response message; resolves when the status is OK, rejects with GrpcWebError otherwise.
/// `headers` are extra metadata (authorization, x-essgraph-dataset); `signal` cancels.
export async function call(base, method, requestBytes, onMessage, { headers = {}, signal } = {}) {
  const resp = await fetch(base + method, {
    method: 'POST',
    headers: { 'content-type': 'application/grpc-web+proto', 'x-grpc-web': '1', ...headers },
    body: frame(requestBytes),
    signal,
  });
  if (!resp.ok) throw new GrpcWebError(14, `HTTP ${resp.status} from ${base}`);
  const headerStatus = resp.headers.get('grpc-status');  // a trailers-only answer
  if (headerStatus !== null && headerStatus !== '0')
    throw new GrpcWebError(Number(headerStatus), percentDecoded(resp.headers.get('grpc-message') ?? ''));
  const reader = resp.body.getReader();
  let buf = new Uint8Array(0);
  let trailers = null;
  for (;;) {
    const { value, done } = await reader.read();
    if (value) {
      const joined = new Uint8Array(buf.length + value.length);
      joined.set(buf);
      joined.set(value, buf.length);
      buf = joined;
      let off = 0;
      while (buf.length - off >= 5) {
        const len = new DataView(buf.buffer, buf.byteOffset + off + 1, 4).getUint32(0);
        if (buf.length - off < 5 + len) break;
        const payload = buf.subarray(off + 5, off + 5 + len);
        if (buf[off] & 0x80) trailers = parseTrailers(payload);
        else onMessage(payload);
        off += 5 + len;
      }
      buf = buf.slice(off);
    }
    if (done) break;
  }
  if (!trailers) {
    if (headerStatus === '0') return;
    throw new GrpcWebError(13, 'the stream ended without a status');
  }
  const code = Number(trailers['grpc-status'] ?? 2);
  if (code !== 0) throw new GrpcWebError(code, percentDecoded(trailers['grpc-message'] ?? ''));
}
