-- A new user's session in a real editor, scripted: Neovim (headless, the
-- version Debian ships: 0.7, so `vim.lsp.start_client` rather than the
-- newer `vim.lsp.start`), set up with the documented bladec.lua, opens the
-- shipped CALVIN domain through `bladec lsp`, sees no errors and the demo
-- findings, makes a precondition contradict the demos and sees the warning
-- to regenerate, types a typo, sees the diagnostic
-- `bladec check` would print, hovers a predicate, undoes the typo and sees
-- the error go away. Run by e2e.sh; exits non-zero on any failure.

local bladec = assert(os.getenv('BLADEC'), 'set BLADEC to the bladec binary')

local function say(msg)
  io.stderr:write('nvim e2e: ' .. msg .. '\n')
end

local function fail(msg)
  say('FAIL: ' .. msg)
  vim.cmd('cquit 1')
end

local ok, err = pcall(function()
  local published = 0
  local default = vim.lsp.handlers['textDocument/publishDiagnostics']
  vim.lsp.handlers['textDocument/publishDiagnostics'] = function(e, result, ctx, config)
    published = published + 1
    return default(e, result, ctx, config)
  end

  local here = assert(os.getenv('E2E_DIR'), 'set E2E_DIR to the folder of bladec.lua')
  vim.cmd('filetype on')
  dofile(here .. '/bladec.lua').setup({ cmd = { bladec, 'lsp' } })
  vim.cmd('edit domain.bpddl')
  local buf = vim.api.nvim_get_current_buf()
  if vim.bo[buf].filetype ~= 'bpddl' then
    return fail('the filetype is ' .. vim.bo[buf].filetype .. ', not bpddl')
  end
  local client
  vim.wait(20000, function()
    for id, _ in pairs(vim.lsp.buf_get_clients(buf)) do
      client = id
    end
    return client ~= nil
  end, 20)
  if not client then
    return fail('the client did not start')
  end

  if not vim.wait(20000, function() return published > 0 end, 20) then
    return fail('no diagnostics were published for the opened domain')
  end
  local errors = vim.diagnostic.get(buf, { severity = vim.diagnostic.severity.ERROR })
  if #errors > 0 then
    return fail('the shipped domain shows errors: ' .. vim.inspect(errors))
  end
  say('opened domain.bpddl: no errors')

  -- The demos/ folder beside the domain is verified: each behavior the
  -- demos exercise carries its error rate (W0101, information).
  local function demo_findings(code)
    local out = {}
    for _, d in ipairs(vim.diagnostic.get(buf)) do
      if d.code == code then
        table.insert(out, d)
      end
    end
    return out
  end
  if not vim.wait(20000, function() return #demo_findings('W0101') > 0 end, 20) then
    return fail('no demo findings (W0101) on the behaviors: ' .. vim.inspect(vim.diagnostic.get(buf)))
  end
  say(string.format('demo findings: %d behaviors verified against demos/', #demo_findings('W0101')))

  -- Requiring the drawer not closed before opening it contradicts the
  -- demos: open-drawer gets a warning to regenerate it (W0100).
  local lrow, lcol
  for i, line in ipairs(vim.api.nvim_buf_get_lines(buf, 0, -1, false)) do
    local s = line:find('(is-close ?drawer)', 1, true)
    if s then
      lrow, lcol = i - 1, s - 1
      break
    end
  end
  if not lrow then
    return fail('no `(is-close ?drawer)` in the domain')
  end
  local literal = '(is-close ?drawer)'
  vim.api.nvim_buf_set_text(buf, lrow, lcol, lrow, lcol + #literal, { '(not ' .. literal .. ')' })
  if not vim.wait(20000, function() return #demo_findings('W0100') > 0 end, 20) then
    return fail('the contradiction gave no W0100: ' .. vim.inspect(vim.diagnostic.get(buf)))
  end
  local w = demo_findings('W0100')[1]
  if w.severity ~= vim.diagnostic.severity.WARN or not w.message:find('open-drawer', 1, true) then
    return fail('unexpected demo finding: ' .. vim.inspect(w))
  end
  say('contradiction shown: ' .. w.message:gsub('\n.*', ''))
  vim.api.nvim_buf_set_text(buf, lrow, lcol, lrow, lcol + #literal + 6, { literal })
  if not vim.wait(20000, function() return #demo_findings('W0100') == 0 end, 20) then
    return fail('the W0100 stayed after the fix')
  end
  say('contradiction fixed: the warning is gone')

  -- Type an `x` into the first `(lifted ?block)`: `lifted` becomes `liftexd`.
  local row, col
  for i, line in ipairs(vim.api.nvim_buf_get_lines(buf, 0, -1, false)) do
    local s = line:find('(lifted ?block)', 1, true)
    if s then
      row, col = i - 1, s -- 0-based row; `s` is the 1-based `(`, so the 0-based `l`
      break
    end
  end
  if not row then
    return fail('no `(lifted ?block)` in the domain')
  end
  vim.api.nvim_buf_set_text(buf, row, col + 5, row, col + 5, { 'x' })

  local found
  local got = vim.wait(20000, function()
    for _, d in ipairs(vim.diagnostic.get(buf)) do
      if d.code == 'E0101' then
        found = d
        return true
      end
    end
    return false
  end, 20)
  if not got then
    return fail('the typo did not produce E0101; diagnostics: ' .. vim.inspect(vim.diagnostic.get(buf)))
  end
  if found.message ~= 'undeclared predicate `liftexd`' then
    return fail('unexpected message: ' .. found.message)
  end
  if found.lnum ~= row or found.col ~= col or found.severity ~= vim.diagnostic.severity.ERROR then
    return fail('wrong place or severity: ' .. vim.inspect(found))
  end
  say(string.format('typo shown: %s %s at %d:%d', found.code, found.message, found.lnum + 1, found.col + 1))

  -- Hover on another predicate use shows its declaration and doc comment.
  local line = vim.api.nvim_buf_get_lines(buf, row - 1, row, false)[1]
  local hover_row, hover_col = row - 1, (line:find('(', 1, true) or 1)
  local answers = vim.lsp.buf_request_sync(buf, 'textDocument/hover', {
    textDocument = { uri = vim.uri_from_bufnr(buf) },
    position = { line = hover_row, character = hover_col },
  }, 10000)
  local text = ''
  for _, a in pairs(answers or {}) do
    if a.result and a.result.contents then
      text = a.result.contents.value or ''
    end
  end
  if not text:find('predicate', 1, true) then
    return fail('hover did not describe a predicate: ' .. vim.inspect(answers))
  end
  say('hover: ' .. text:gsub('\n', ' '):sub(1, 80))

  -- Undo the typo: the error goes away.
  vim.api.nvim_buf_set_text(buf, row, col + 5, row, col + 6, { '' })
  local cleared = vim.wait(20000, function()
    for _, d in ipairs(vim.diagnostic.get(buf)) do
      if d.code == 'E0101' then
        return false
      end
    end
    return true
  end, 20)
  if not cleared then
    return fail('the error stayed after the fix')
  end
  say('typo fixed: the error is gone')

  vim.lsp.stop_client(client)
  vim.wait(5000, function() return vim.lsp.get_client_by_id(client) == nil end, 20)
  say('ok')
end)

if not ok then
  fail(tostring(err))
else
  vim.cmd('qall!')
end
