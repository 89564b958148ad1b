// A check of the TextMate grammar that needs no editor: every pattern
// compiles as a JavaScript regular expression (Oniguruma is a superset for
// what the grammar uses) and the main token kinds match what they should.

import * as fs from 'fs';
import * as path from 'path';

interface Rule { match?: string; begin?: string; end?: string; name?: string; patterns?: Rule[]; include?: string }

const grammar = JSON.parse(fs.readFileSync(path.join(__dirname, '..', 'syntaxes', 'bpddl.tmLanguage.json'), 'utf8'));
const rules: Rule[] = [];
const walk = (r: Rule) => { rules.push(r); (r.patterns || []).forEach(walk); };
(grammar.patterns as Rule[]).forEach(walk);
Object.values(grammar.repository as Record<string, Rule>).forEach(walk);

const byName = new Map<string, RegExp>();
for (const r of rules) {
  for (const src of [r.match, r.begin, r.end]) {
    if (src === undefined) continue;
    const re = new RegExp(src);
    if (r.name && r.match) byName.set(r.name, re);
  }
}
const expect = (scope: string, text: string, yes: boolean) => {
  const re = byName.get(scope);
  if (!re) throw new Error(`no rule with scope ${scope}`);
  const m = re.exec(text);
  const hit = m !== null && m[0] === text;
  if (hit !== yes) throw new Error(`${scope} ${yes ? 'should' : 'should not'} match ${JSON.stringify(text)}`);
};
expect('keyword.other.section.bpddl', ':precondition-level', true);
expect('variable.parameter.bpddl', '?block', true);
expect('constant.numeric.bpddl', '-1.5', true);
expect('comment.line.semicolon.bpddl', '; a comment', true);
expect('keyword.control.bpddl', 'forall', true);
expect('keyword.control.bpddl', 'forall-x', false);
console.log(`grammar ok: ${rules.length} rules`);
