// Starts `bladec lsp` for .bpddl/.pddl files. Everything the editor shows
// (diagnostics, hover, navigation, rename, completion, formatting, semantic
// highlighting, quick fixes) comes from the server; the TextMate grammar
// only colours the text until the server's semantic tokens arrive.

import * as vscode from 'vscode';
import { LanguageClient, LanguageClientOptions, ServerOptions } from 'vscode-languageclient/node';

let client: LanguageClient | undefined;

export async function activate(context: vscode.ExtensionContext): Promise<void> {
  const command = vscode.workspace.getConfiguration('bladec').get<string>('path') || 'bladec';
  const serverOptions: ServerOptions = { command, args: ['lsp'] };
  const clientOptions: LanguageClientOptions = {
    documentSelector: [{ scheme: 'file', language: 'bpddl' }, { scheme: 'untitled', language: 'bpddl' }],
    // Domains and problems on disk link to each other: tell the server when they change.
    synchronize: { fileEvents: vscode.workspace.createFileSystemWatcher('**/*.{bpddl,pddl}') },
  };
  client = new LanguageClient('bladec', 'bladec', serverOptions, clientOptions);
  context.subscriptions.push(
    vscode.commands.registerCommand('bladec.restart', async () => {
      await client?.restart();
    }),
  );
  try {
    await client.start();
  } catch (e) {
    void vscode.window.showErrorMessage(`bladec: cannot start \`${command} lsp\` (${e}). Set "bladec.path" to the bladec executable.`);
  }
}

export async function deactivate(): Promise<void> {
  await client?.stop();
}
