'use strict'
// The plugin against a fake pilot (an HTTP server on 127.0.0.1 playing the pilot's control
// channel) and a fake Signal K server (the `app` object a plugin is given): every provider
// method the Autopilot API v2 routes call, and every kind of malformed or missing reply.
// Nothing here may throw out of the plugin: an exception or an unhandled rejection would
// end the host's (the Signal K server's) process.
const test = require('node:test')
const assert = require('node:assert/strict')
const http = require('node:http')
const NOTES = require('../notifications.json')
const makePlugin = require('../index.js')

const TOKEN = 'test-token-0123456789abcdef'

// a state as the pilot sends it (helm/skcontrol.py status())
function pilotState (over = {}) {
  const notes = {}
  for (const path of Object.values(NOTES.alarms)) {
    notes[path] = { state: 'normal', method: [], message: path }
  }
  return Object.assign({
    device: 'coursekeeper',
    state: 'enabled',
    engaged: true,
    mode: 'compass',
    target: 0.5,
    options: {
      states: [{ name: 'enabled', engaged: true }, { name: 'disabled', engaged: false }],
      modes: ['compass', 'dodge'],
      actions: [{ id: 'dodge', name: 'Dodge', available: true }]
    },
    actions: [],
    notifications: notes,
    heading: 0.49,
    reason: '',
    t: 12.3
  }, over)
}

// the fake pilot: `answer(req, body)` returns { status, body (object or raw string) } or
// 'hang' (never answers) or 'destroy' (closes the socket)
async function fakePilot (answer) {
  const seen = []
  const srv = http.createServer((req, res) => {
    let data = ''
    req.on('data', (c) => { data += c })
    req.on('end', () => {
      const body = data ? JSON.parse(data) : undefined
      seen.push({ method: req.method, url: req.url, auth: req.headers.authorization, body })
      const a = answer(req, body)
      if (a === 'hang') return
      if (a === 'destroy') { req.socket.destroy(); return }
      const text = typeof a.body === 'string' ? a.body : JSON.stringify(a.body)
      res.writeHead(a.status, { 'Content-Type': 'application/json' })
      res.end(text)
    })
  })
  await new Promise((resolve) => srv.listen(0, '127.0.0.1', resolve))
  return { srv, seen, url: `http://127.0.0.1:${srv.address().port}` }
}

function fakeApp () {
  const app = {
    errors: [],
    statuses: [],
    updates: [],
    messages: [],
    provider: null,
    registerAutopilotProvider (p, devices) { app.provider = p; app.devices = devices },
    autopilotUpdate (device, value) { app.updates.push({ device, value }) },
    handleMessage (id, delta) { app.messages.push({ id, delta }) },
    setPluginError (m) { app.errors.push(m) },
    setPluginStatus (m) { app.statuses.push(m) }
  }
  return app
}

async function started (answer, options = {}) {
  const pilot = await fakePilot(answer)
  const app = fakeApp()
  const plugin = makePlugin(app)
  plugin.start(Object.assign({ pilotUrl: pilot.url, token: TOKEN, allowCommands: true,
    pollMs: 5000, timeoutMs: 300 }, options))
  return { pilot, app, plugin, close: () => { plugin.stop(); pilot.srv.close() } }
}

const settle = () => new Promise((resolve) => setTimeout(resolve, 50))

// wait until `ready()` holds (the first poll answered), at most `ms`: a loaded machine may take
// far longer than `settle` to serve a poll over 127.0.0.1, and a test must not fail for that
async function until (ready, ms = 10000) {
  const t0 = Date.now()
  while (!ready() && Date.now() - t0 < ms) await settle()
}

test('the getters read the pilot\'s state with the token', async () => {
  const r = await started(() => ({ status: 200, body: pilotState() }))
  try {
    const p = r.app.provider
    assert.deepEqual(r.app.devices, ['coursekeeper'])
    const data = await p.getData()
    assert.equal(data.state, 'enabled')
    assert.equal(data.engaged, true)
    assert.equal(data.mode, 'compass')
    assert.equal(data.target, 0.5)
    assert.deepEqual(data.options.modes, ['compass', 'dodge'])
    assert.equal(await p.getState(), 'enabled')
    assert.equal(await p.getMode(), 'compass')
    assert.equal(await p.getTarget(), 0.5)
    assert.ok(r.pilot.seen.every((s) => s.auth === `Bearer ${TOKEN}` && s.url === '/state' &&
      s.method === 'GET'))
  } finally { r.close() }
})

// every provider method the API's v2 routes call, with the pilot's request it becomes
const COMMANDS = [
  ['setState', ['enabled'], { method: 'setState', value: 'enabled' }],
  ['setMode', ['compass'], { method: 'setMode', value: 'compass' }],
  ['setTarget', [0.25], { method: 'setTarget', value: 0.25 }],
  ['adjustTarget', [-0.1], { method: 'adjustTarget', value: -0.1 }],
  ['engage', [], { method: 'engage' }],
  ['disengage', [], { method: 'disengage' }],
  ['dodge', [0.2], { method: 'dodge', value: 0.2 }],
  ['dodge', [null], { method: 'dodge', value: null }],
  ['tack', ['port'], { method: 'tack', value: 'port' }],
  ['gybe', ['starboard'], { method: 'gybe', value: 'starboard' }],
  ['courseCurrentPoint', [], { method: 'courseCurrentPoint' }],
  ['courseNextPoint', [], { method: 'courseNextPoint' }]
]

test('every command is forwarded as POST /command; a refusal keeps the pilot\'s code',
  async () => {
    const r = await started((req, body) => req.url === '/state'
      ? { status: 200, body: pilotState() }
      : body.method === 'tack'
        ? { status: 501, body: { state: 'FAILED', statusCode: 501, message: 'no tacking' } }
        : { status: 200, body: { state: 'COMPLETED', statusCode: 200,
          status: pilotState({ target: 0.75 }) } })
    try {
      for (const [name, args, want] of COMMANDS) {
        const n = r.pilot.seen.length
        if (name === 'tack') {
          await assert.rejects(r.app.provider[name](...args),
            (e) => e.statusCode === 501 && e.message === 'no tacking')
        } else {
          await r.app.provider[name](...args)
        }
        const sent = r.pilot.seen.slice(n).filter((s) => s.url === '/command')
        assert.equal(sent.length, 1, name)
        assert.equal(sent[0].method, 'POST')
        assert.deepEqual(sent[0].body, want)
      }
      // the state in a command's reply is sent to the server at once
      assert.ok(r.app.updates.some((u) => u.value.target === 0.75))
    } finally { r.close() }
  })

test('commands are refused without "Allow commands", and nothing reaches the pilot',
  async () => {
    const r = await started(() => ({ status: 200, body: pilotState() }),
      { allowCommands: false })
    try {
      for (const [name, args] of COMMANDS) {
        await assert.rejects(r.app.provider[name](...args), (e) => e.statusCode === 403)
      }
      assert.ok(r.pilot.seen.every((s) => s.url === '/state'))
    } finally { r.close() }
  })

test('alarms: the API\'s own through autopilotUpdate, the others as deltas', async () => {
  const st = pilotState()
  st.notifications.headingSensorFail = { state: 'alarm', method: ['visual', 'sound'],
    message: '002 HEADING SENSOR FAIL' }
  st.notifications.heading = { state: 'alarm', method: ['visual'], message: '001' }
  const r = await started(() => ({ status: 200, body: st }))
  try {
    const headingAlarm = () => r.app.updates.find((u) => u.value.alarm &&
      u.value.alarm.path === 'heading')
    await until(() => headingAlarm() !== undefined && r.app.messages.length > 0)
    const alarm = headingAlarm()
    assert.equal(alarm.value.alarm.value.state, 'alarm')
    const values = r.app.messages.flatMap((m) => m.delta.updates[0].values)
    const hsf = values.find((v) => v.path === NOTES.prefix + 'headingSensorFail')
    assert.equal(hsf.value.state, 'alarm')
    // the API's own alarms never go out as deltas
    assert.ok(!values.some((v) => NOTES.normalised.some((n) => v.path === NOTES.prefix + n)))
  } finally { r.close() }
})

// replies that are not a state: each must leave the autopilot off-line with the reason set
const MALFORMED = [
  ['200 without options', { status: 200, body: pilotState({ options: undefined }) }, true],
  ['200 with options null', { status: 200, body: pilotState({ options: null }) }, true],
  ['200, actions not a list', { status: 200,
    body: pilotState({ options: { actions: 'x', modes: 3, states: {} } }) }, true],
  ['200, notifications a list', { status: 200, body: pilotState({ notifications: [1] }) },
    true],
  ['200, notifications of null', { status: 200,
    body: pilotState({ notifications: { headingSensorFail: null, 'a.b': {} } }) }, true],
  ['200, target a string', { status: 200, body: pilotState({ target: 'north' }) }, true],
  ['200, an empty object', { status: 200, body: {} }, false],
  ['200, a list', { status: 200, body: [pilotState()] }, false],
  ['200, null', { status: 200, body: 'null' }, false],
  ['200, a number', { status: 200, body: '42' }, false],
  ['200, state not a string', { status: 200, body: pilotState({ state: 7 }) }, false],
  ['200, not JSON', { status: 200, body: '<html>oops</html>' }, false],
  ['200, cut short', { status: 200, body: '{"state": "enab' }, false],
  ['500 HTML', { status: 500, body: '<h1>500</h1>' }, false],
  ['503 JSON', { status: 503, body: { message: 'the pilot has not ticked yet' } }, false],
  ['401', { status: 401, body: { message: 'unauthorised' } }, false],
  ['the connection closed', 'destroy', false],
  ['no answer (timeout)', 'hang', false]
]

for (const [what, reply, usable] of MALFORMED) {
  test(`a malformed reply never throws: ${what}`, async () => {
    const r = await started(() => reply)
    try {
      await settle()
      const data = await r.app.provider.getData() // never rejects
      if (usable) {
        assert.equal(data.state, 'enabled') // what is good in it is used
        assert.ok(Array.isArray(data.options.actions))
        assert.ok(data.target === null || typeof data.target === 'number')
      } else {
        assert.equal(data.state, 'off-line')
        assert.ok(r.app.errors.length > 0, 'the reason is shown')
      }
      // a command on such a pilot: done or refused with an HTTP status, never a crash
      let err = null
      try { await r.app.provider.engage() } catch (e) { err = e }
      assert.ok(err === null || (Number.isInteger(err.statusCode) && err.statusCode >= 400))
    } finally { r.close() }
  })
}

test('a command whose reply is malformed is refused with a status, never a crash',
  async () => {
    for (const reply of [{ status: 200, body: 'nope' }, { status: 200, body: 'null' },
      { status: 409, body: '[]' }, { status: 302, body: {} }, 'destroy', 'hang']) {
      const r = await started((req) => req.url === '/state'
        ? { status: 200, body: pilotState() } : reply)
      try {
        let err = null
        try { await r.app.provider.engage() } catch (e) { err = e }
        if (reply !== 'hang' && reply !== 'destroy' && reply.status === 200 &&
          reply.body === 'null') {
          assert.equal(err, null) // HTTP 200: done, though there is no state to show
        } else {
          assert.ok(err && Number.isInteger(err.statusCode) && err.statusCode >= 400,
            JSON.stringify(reply))
        }
      } finally { r.close() }
    }
  })

test('the poll survives a server API that throws, and says so', async () => {
  const pilot = await fakePilot(() => ({ status: 200, body: pilotState() }))
  const app = fakeApp()
  app.autopilotUpdate = () => { throw new Error('server API broke') }
  const plugin = makePlugin(app)
  plugin.start({ pilotUrl: pilot.url, token: TOKEN, pollMs: 100, timeoutMs: 300 })
  try {
    await new Promise((resolve) => setTimeout(resolve, 350))
    assert.ok(app.errors.some((e) => e.includes('server API broke')))
  } finally { plugin.stop(); pilot.srv.close() }
})

test('settings that would send the token off the machine are refused', () => {
  for (const url of ['http://192.0.2.1:10111', 'https://127.0.0.1:10111', 'not a url']) {
    const app = fakeApp()
    makePlugin(app).start({ pilotUrl: url, token: TOKEN })
    assert.equal(app.provider, null, url)
    assert.equal(app.errors.length, 1)
  }
  const app = fakeApp()
  makePlugin(app).start({ pilotUrl: 'http://127.0.0.1:1', token: 'short' })
  assert.equal(app.provider, null)
})
