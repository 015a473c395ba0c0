// The edited ruleset (plain data, as the server read it), undo / redo, and the evaluation loop.
import { post } from './api.js';

export const state = {
  data: null,          // the ruleset being edited (JSON; infinities as ".inf" strings)
  session: null,       // what GET /api/session said
  result: null,        // the last answer of /api/evaluate
  good: null,          // the last answer for a valid ruleset (what the plots show)
  view: { x: null, y: null, output: null, n: 201, point: {} },
  selected: null,      // the variable shown in the variables pane
  undo: [], redo: [],
  phases: [],         // per answer: ms drawing the surface, the viewer, the terms, the issues
  latencies: [],       // per answer: ms from the edit to the frame after the redraw; server ms
};

const listeners = { result: [], data: [] };
export function on(kind, fn) { listeners[kind].push(fn); }
function emit(kind, arg) { for (const fn of listeners[kind]) fn(arg); }

// Change the data. `mutate(data)` edits it in place; `group` merges successive edits of one
// gesture (a drag) into one undo step.
let openGroup = null;
export function commit(mutate, { group = null, rebuild = true } = {}) {
  if (group === null || group !== openGroup) {
    state.undo.push(JSON.stringify(state.data));
    if (state.undo.length > 200) state.undo.shift();
    state.redo = [];
  }
  openGroup = group;
  mutate(state.data);
  emit('data', { rebuild });
  evaluate();
}
export function endGroup() { openGroup = null; }

export function undo() {
  if (!state.undo.length) return;
  state.redo.push(JSON.stringify(state.data));
  state.data = JSON.parse(state.undo.pop());
  openGroup = null;
  emit('data', { rebuild: true });
  evaluate();
}
export function redo() {
  if (!state.redo.length) return;
  state.undo.push(JSON.stringify(state.data));
  state.data = JSON.parse(state.redo.pop());
  openGroup = null;
  emit('data', { rebuild: true });
  evaluate();
}

// One request in flight at a time; edits made meanwhile are sent together when it returns.
let inflight = false;
let pending = null;
export function evaluate() {
  const started = performance.now();
  if (inflight) { pending = pending ?? started; return; }
  send(started);
}
async function send(started) {
  inflight = true;
  const sent = performance.now();
  const answer = await post('/api/evaluate', { data: state.data, view: state.view });
  const received = performance.now();
  inflight = false;
  if (answer.ok) {
    state.result = answer.body;
    if (answer.body.valid) state.good = answer.body;
    emit('result', answer.body);
    const drawn = performance.now(), server = answer.body.server_ms;
    requestAnimationFrame(() => state.latencies.push({
      ms: performance.now() - started, server, queued: sent - started,
      request: received - sent, draw: drawn - received, frame: performance.now() - drawn,
    }));
  }
  if (pending !== null) { const next = pending; pending = null; send(next); }
}
export function idle() { return !inflight && pending === null; }
