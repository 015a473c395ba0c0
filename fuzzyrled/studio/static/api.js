// The JSON API of the studio's server: every request carries the session's token.
const token = document.querySelector('meta[name="studio-token"]').content;

async function request(method, path, body) {
  const response = await fetch(path, {
    method,
    headers: { 'X-Studio-Token': token, 'Content-Type': 'application/json' },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  let content = null;
  try { content = await response.json(); } catch (err) { content = { error: String(err) }; }
  return { status: response.status, ok: response.ok, body: content };
}

export const get = (path) => request('GET', path);
export const post = (path, body) => request('POST', path, body);

// Base64 of little-endian float32 (or uint8) bytes -> a typed array.
export function floats(text) {
  const bytes = bytesOf(text);
  return new Float32Array(bytes.buffer, 0, bytes.length / 4);
}
export function bytesOf(text) {
  const raw = atob(text);
  const bytes = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
  return bytes;
}

// Numbers as the server sends them: infinities travel as the strings ".inf" / "-.inf".
export function num(value) {
  if (value === '.inf') return Infinity;
  if (value === '-.inf') return -Infinity;
  if (value === '.nan') return NaN;
  return typeof value === 'number' ? value : NaN;
}
export function wire(value) {
  if (value === Infinity) return '.inf';
  if (value === -Infinity) return '-.inf';
  if (Number.isNaN(value)) return '.nan';
  return value;
}
export function show(value) {
  const v = num(value);
  if (v === Infinity) return 'inf';
  if (v === -Infinity) return '-inf';
  return typeof value === 'number' ? String(+value.toPrecision(10)) : String(value);
}
