-- Neovim setup for bladec's language server (works with Neovim 0.7, the
-- version Debian 12 ships, and later). From your init.lua:
--
--   dofile('/path/to/bladec/lsp/editors/neovim/bladec.lua').setup()
--   -- or, with bladec not on PATH:
--   dofile('/path/to/bladec/lsp/editors/neovim/bladec.lua').setup({ cmd = { '/path/to/bladec', 'lsp' } })
--
-- .bpddl files get the filetype `bpddl` (.pddl keeps Vim's `pddl`); the server
-- serves both. It starts once
-- per project root (the nearest folder above the file with a `bladec.toml`
-- or `.git`, else the file's folder) and all its files share it.

local M = {}

local function root_of(file)
  local dir = vim.fn.fnamemodify(file, ':p:h')
  local toml = vim.fn.findfile('bladec.toml', dir .. ';')
  if toml ~= '' then
    return vim.fn.fnamemodify(toml, ':p:h')
  end
  local git = vim.fn.finddir('.git', dir .. ';')
  if git ~= '' then
    return vim.fn.fnamemodify(git, ':p:h:h')
  end
  return dir
end

function M.setup(opts)
  opts = opts or {}
  local cmd = opts.cmd or { 'bladec', 'lsp' }
  local clients = {}
  -- Plain autocommands rather than vim.filetype.add, which 0.7 only
  -- honours with filetype.lua enabled. Vim itself calls .pddl `pddl`.
  vim.api.nvim_create_autocmd({ 'BufRead', 'BufNewFile' }, { pattern = '*.bpddl', command = 'setfiletype bpddl' })
  vim.api.nvim_create_autocmd('FileType', {
    pattern = { 'bpddl', 'pddl' },
    callback = function(args)
      local root = root_of(vim.api.nvim_buf_get_name(args.buf))
      local id = clients[root]
      if not id or not vim.lsp.get_client_by_id(id) then
        id = vim.lsp.start_client({
          name = 'bladec',
          cmd = cmd,
          root_dir = root,
          workspace_folders = { { uri = vim.uri_from_fname(root), name = vim.fn.fnamemodify(root, ':t') } },
          on_attach = opts.on_attach,
        })
        clients[root] = id
      end
      if id then
        vim.lsp.buf_attach_client(args.buf, id)
      end
    end,
  })
end

return M
