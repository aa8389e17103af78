'use strict'
/*
 * coursekeeper-autopilot: a Signal K server plugin that makes the coursekeeper pilot a
 * provider of the Autopilot API v2 (device "coursekeeper").
 *
 * Thin on purpose: every provider method is forwarded to the pilot's control channel
 * (loopback HTTP, a token; `coursekeeper pilot --signalk-control PORT`), and the pilot
 * decides.  The plugin keeps no state of its own beyond what it last told the server:
 * it polls the pilot's state and sends what changed with app.autopilotUpdate (state, mode,
 * target, engaged, actions, the OFF HEADING alarm as the API's `heading` alarm) and
 * app.handleMessage (the pilot's other alarms under notifications.steering.autopilot.*).
 * Radians everywhere.  See docs/signalk.md in the coursekeeper repository.
 */
const NOTES = require('./notifications.json') // shared with the pilot (helm/skcontrol.py)
const DEVICE = 'coursekeeper'
const NORMALISED = NOTES.normalised // the API's own alarms: sent with app.autopilotUpdate
const PREFIX = NOTES.prefix // the pilot's other alarms: deltas under this path
const TIMEOUT_MS = 3000 // a request to the pilot's channel gives up after this
const LOOPBACK = ['127.0.0.1', 'localhost', '[::1]']
const OFFLINE = {
  options: {
    states: [{ name: 'enabled', engaged: true }, { name: 'disabled', engaged: false }],
    modes: ['compass'],
    actions: []
  },
  target: null,
  mode: null,
  state: 'off-line',
  engaged: false
}

module.exports = function (app) {
  const plugin = {
    id: 'coursekeeper-autopilot',
    name: 'coursekeeper autopilot',
    description: 'Autopilot API v2 provider for the coursekeeper heading autopilot'
  }
  let opts = null
  let timer = null
  let sent = {} // what the server was last told: field -> JSON text
  let busy = false

  plugin.schema = {
    type: 'object',
    required: ['pilotUrl', 'token'],
    properties: {
      pilotUrl: {
        type: 'string',
        title: 'The pilot\'s control channel (loopback only)',
        description: 'http://127.0.0.1:PORT, PORT as given to the pilot\'s --signalk-control',
        default: 'http://127.0.0.1:10111'
      },
      token: {
        type: 'string',
        title: 'Token',
        description: 'the first line of the file given to the pilot\'s --signalk-token-file'
      },
      allowCommands: {
        type: 'boolean',
        title: 'Allow commands from Signal K (engage, disengage, target, dodge)',
        description: 'Off: the autopilot is shown but every command is refused. Anyone ' +
          'with write access to this server can steer the ship when this is on.',
        default: false
      },
      pollMs: {
        type: 'number',
        title: 'State poll period (ms)',
        default: 500,
        minimum: 100,
        maximum: 5000
      },
      timeoutMs: {
        type: 'number',
        title: 'A request to the pilot gives up after (ms)',
        default: TIMEOUT_MS,
        minimum: 100,
        maximum: 10000
      }
    }
  }

  // the pilot's state as the plugin uses it, whatever came: a state that is not an object
  // with a string `state` is no state (null: off-line); fields of the wrong kind are dropped
  function checked (st) {
    if (st === null || typeof st !== 'object' || Array.isArray(st) ||
      typeof st.state !== 'string') return null
    const o = st.options
    const options = o !== null && typeof o === 'object' && !Array.isArray(o)
      ? { states: Array.isArray(o.states) ? o.states : OFFLINE.options.states,
          modes: Array.isArray(o.modes) ? o.modes : OFFLINE.options.modes,
          actions: Array.isArray(o.actions) ? o.actions : [] }
      : OFFLINE.options
    const n = st.notifications
    const notifications = {}
    if (n !== null && typeof n === 'object' && !Array.isArray(n)) {
      for (const [path, value] of Object.entries(n)) {
        if (/^[A-Za-z][A-Za-z0-9]{0,63}$/.test(path) && value !== null &&
          typeof value === 'object') notifications[path] = value
      }
    }
    const target = typeof st.target === 'number' && Number.isFinite(st.target) ? st.target
      : null
    return { state: st.state, mode: typeof st.mode === 'string' ? st.mode : null, target,
      engaged: st.engaged === true, options, notifications,
      reason: typeof st.reason === 'string' ? st.reason : '' }
  }

  function failure (statusCode, message) {
    const e = new Error(message)
    e.statusCode = statusCode
    e.state = 'FAILED'
    return e
  }

  async function pilot (path, body) {
    let r
    try {
      r = await fetch(opts.pilotUrl + path, {
        method: body === undefined ? 'GET' : 'POST',
        headers: { Authorization: `Bearer ${opts.token}`, 'Content-Type': 'application/json' },
        body: body === undefined ? undefined : JSON.stringify(body),
        signal: AbortSignal.timeout(opts.timeoutMs || TIMEOUT_MS)
      })
    } catch (err) {
      throw failure(503, `coursekeeper pilot unreachable at ${opts.pilotUrl}: ${err.message}`)
    }
    let reply
    try {
      reply = await r.json()
    } catch (err) {
      throw failure(502, `coursekeeper pilot: not a JSON reply (HTTP ${r.status})`)
    }
    return { status: r.status, reply }
  }

  async function state () {
    try {
      const { status, reply } = await pilot('/state')
      if (status === 200) {
        const st = checked(reply)
        if (st !== null) return st
        app.setPluginError('pilot: a state without the fields of one (HTTP 200)')
        return null
      }
      app.setPluginError(`pilot: ${message(reply) || status}`)
    } catch (err) {
      app.setPluginError(err.message)
    }
    return null
  }

  function message (reply) {
    return reply !== null && typeof reply === 'object' && typeof reply.message === 'string'
      ? reply.message.slice(0, 200) : ''
  }

  function info (st) {
    if (st === null) return OFFLINE
    return { options: st.options, target: st.target, mode: st.mode, state: st.state,
      engaged: st.engaged }
  }

  // send to the server what changed since the last time (null: the pilot is unreachable)
  function update (st) {
    const i = info(st)
    const ap = {}
    for (const k of ['state', 'mode', 'target', 'engaged']) {
      const v = JSON.stringify(i[k])
      if (sent[k] !== v) { sent[k] = v; ap[k] = i[k] }
    }
    const acts = JSON.stringify(i.options.actions)
    if (sent.actions !== acts) { sent.actions = acts; ap.actions = i.options.actions }
    if (Object.keys(ap).length) app.autopilotUpdate(DEVICE, ap)
    const notes = st === null ? {} : st.notifications
    const values = []
    for (const [path, value] of Object.entries(notes)) {
      const v = JSON.stringify(value)
      if (sent['n.' + path] === v) continue
      sent['n.' + path] = v
      if (NORMALISED.includes(path)) {
        app.autopilotUpdate(DEVICE, { alarm: { path, value } })
      } else {
        values.push({ path: PREFIX + path, value })
      }
    }
    // $source: the plugin's id (the server sets it for a plugin's deltas)
    if (values.length) app.handleMessage(plugin.id, { updates: [{ values }] })
    if (st !== null) app.setPluginStatus(`pilot ${st.state}, ${st.mode}` +
      (st.reason ? ` (${st.reason})` : ''))
  }

  // never throws: a fault of the server's API (or of this plugin) is shown as the plugin's
  // error, it must not become an unhandled rejection that ends the server's process
  async function poll () {
    if (busy) return
    busy = true
    try {
      update(await state())
    } catch (err) {
      try { app.setPluginError(`coursekeeper plugin: ${err.message}`) } catch (e) {}
    } finally { busy = false }
  }

  async function command (method, value) {
    if (!opts.allowCommands) {
      throw failure(403, 'commands from Signal K are off: switch on "Allow commands" in the ' +
        'coursekeeper autopilot plugin\'s settings')
    }
    const { status, reply } = await pilot('/command', { method, value })
    const st = reply !== null && typeof reply === 'object' ? checked(reply.status) : null
    if (st !== null) update(st)
    const code = Number.isInteger(status) && status >= 400 && status <= 599 ? status : 502
    if (status !== 200) throw failure(code, message(reply) || `pilot: HTTP ${status}`)
  }

  const provider = {
    getData: async () => info(await state()),
    getState: async () => info(await state()).state,
    getMode: async () => info(await state()).mode,
    getTarget: async () => info(await state()).target,
    setState: (value) => command('setState', value),
    setMode: (value) => command('setMode', value),
    setTarget: (value) => command('setTarget', value),
    adjustTarget: (value) => command('adjustTarget', value),
    engage: () => command('engage'),
    disengage: () => command('disengage'),
    dodge: (value) => command('dodge', value),
    tack: (direction) => command('tack', direction),
    gybe: (direction) => command('gybe', direction),
    courseCurrentPoint: () => command('courseCurrentPoint'),
    courseNextPoint: () => command('courseNextPoint')
  }

  plugin.start = function (options) {
    opts = Object.assign({ pilotUrl: 'http://127.0.0.1:10111', allowCommands: false,
      pollMs: 500, timeoutMs: TIMEOUT_MS }, options)
    opts.timeoutMs = Math.min(10000, Math.max(100, Number(opts.timeoutMs) || TIMEOUT_MS))
    let url
    try {
      url = new URL(opts.pilotUrl)
    } catch (err) {
      app.setPluginError(`pilotUrl ${opts.pilotUrl}: not a URL`)
      return
    }
    if (url.protocol !== 'http:' || !LOOPBACK.includes(url.hostname)) {
      app.setPluginError(`pilotUrl ${opts.pilotUrl}: http:// on the loopback interface only ` +
        '(127.0.0.1, localhost, [::1]): the token would cross the network')
      return
    }
    opts.pilotUrl = url.origin
    if (typeof opts.token !== 'string' || opts.token.length < 16) {
      app.setPluginError('token: at least 16 characters (the pilot\'s --signalk-token-file)')
      return
    }
    const ms = Math.min(5000, Math.max(100, Number(opts.pollMs) || 500))
    sent = {}
    app.registerAutopilotProvider(provider, [DEVICE])
    timer = setInterval(poll, ms)
    poll()
  }

  plugin.stop = function () {
    if (timer) clearInterval(timer)
    timer = null
    sent = {}
  }

  return plugin
}
