import pytest

from orchestrator.bt import (
    RUNNING,
    SUCCESS,
    Blackboard,
    InputPort,
    OutputPort,
    Registry,
    StatefulAction,
    Tree,
    TreeXmlError,
    TreeXmlWarning,
    load_tree,
    load_tree_file,
    save_tree,
    tree_nodes_model,
)
from orchestrator.bt.testing import ManualClock

FIG6 = """<root BTCPP_format="4">
  <BehaviorTree ID="PlanManagerTree">
    <ReactiveSequence>
      <PlanFeasible/>
      <Sequence>
        <undock r="idmind"/>
        <move_base source="dock" destination="warehouse_1" r="idmind"/>
        <wait_until_loading l="warehouse_1" o="box_1" r="idmind"/>
        <move_base source="warehouse_1" destination="workstation_1" r="idmind"/>
        <wait_until_unload l="workstation_1" o="box_1" r="idmind"/>
        <dock r="idmind"/>
      </Sequence>
    </ReactiveSequence>
  </BehaviorTree>
</root>
"""


@pytest.fixture
def registry():
    reg = Registry()
    calls = []
    reg.calls = calls  # type: ignore[attr-defined]

    def start(node):
        calls.append((node.id,) + tuple(node.get_input(p.name) for p in node.declared_ports))
        return RUNNING

    def running(node):
        return SUCCESS

    reg.register_condition("PlanFeasible", lambda node: node.context is None or node.context.get("ok", True))
    for name, ports in [
        ("undock", "r"),
        ("move_base", "source destination r"),
        ("wait_until_loading", "l o r"),
        ("wait_until_unload", "l o r"),
        ("dock", "r"),
    ]:
        reg.register_action(name, start, running, ports=[InputPort(p) for p in ports.split()])
    return reg


def test_fig6_tree_loads_and_runs_the_plan_in_order(registry):
    tree = load_tree(FIG6, registry)
    assert tree.tree_id == "PlanManagerTree"
    for _ in range(20):
        tree.tick()
        if tree.status is SUCCESS:
            break
    assert tree.status is SUCCESS
    assert registry.calls == [
        ("undock", "idmind"),
        ("move_base", "dock", "warehouse_1", "idmind"),
        ("wait_until_loading", "warehouse_1", "box_1", "idmind"),
        ("move_base", "warehouse_1", "workstation_1", "idmind"),
        ("wait_until_unload", "workstation_1", "box_1", "idmind"),
        ("dock", "idmind"),
    ]


def test_fig6_round_trip_gives_the_same_tree(registry):
    first = load_tree(FIG6, registry)
    text = save_tree(first)
    second = load_tree(text, registry)
    assert second.structure() == first.structure()
    assert save_tree(second) == text
    assert '<move_base source="dock" destination="warehouse_1" r="idmind"/>' in text


def test_saved_document_carries_tree_nodes_model_for_groot(registry):
    text = save_tree(load_tree(FIG6, registry))
    assert "<TreeNodesModel>" in text
    assert '<Condition ID="PlanFeasible"/>' in text
    assert '<input_port name="destination" type="std::string"/>' in text
    assert 'ID="Sequence"' not in text  # BTCPP built-ins are known to Groot2


def test_registry_model_lists_custom_nodes_and_recovery_node(registry):
    registry.register_action("beep", lambda n: SUCCESS, ports=[InputPort("loud", bool, False, "make noise")])
    text = tree_nodes_model(registry)
    assert '<input_port name="loud" type="bool" default="false">make noise</input_port>' in text
    assert '<Action ID="wait_until_unload">' in text
    assert '<Control ID="RecoveryNode">' in text
    assert 'ID="ReactiveSequence"' not in text


def _error(xml, registry, **kw) -> TreeXmlError:
    with pytest.raises(TreeXmlError) as info:
        load_tree(xml, registry, source="plan.xml", **kw)
    return info.value


def test_unknown_node_error_names_the_line_and_a_close_match(registry):
    bad = FIG6.replace('<dock r="idmind"/>', '<docking r="idmind"/>')
    err = _error(bad, registry)
    assert err.line == 11 and "plan.xml:11" in str(err)
    assert "unknown node <docking>" in str(err) and "'dock'" in str(err)


def test_unknown_port_error_names_the_line(registry):
    err = _error(FIG6.replace('<undock r="idmind"/>', '<undock robot="idmind"/>'), registry)
    assert err.line == 6 and "unknown port 'robot'" in str(err)


@pytest.mark.parametrize(
    "xml, line, message",
    [
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<Sequence>\n<undock/>\n</Sequence>\n</BehaviorTree>\n</root>',
            4,
            "required port 'r' missing",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<Parallel success_count="x">\n<AlwaysSuccess/>\n'
            "</Parallel>\n</BehaviorTree>\n</root>",
            3,
            "'success_count'='x' is not a valid int",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<Parallel success_count="3">\n<AlwaysSuccess/>\n'
            "</Parallel>\n</BehaviorTree>\n</root>",
            3,
            "does not fit 1 children",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<Parallel success_count="{}">\n<AlwaysSuccess/>\n'
            "</Parallel>\n</BehaviorTree>\n</root>",
            3,
            "'success_count'='{}' is not a valid int",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<Inverter>\n<AlwaysSuccess/>\n<AlwaysSuccess/>\n'
            "</Inverter>\n</BehaviorTree>\n</root>",
            3,
            "needs exactly 1 children, has 2",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<RecoveryNode>\n<AlwaysSuccess/>\n'
            "</RecoveryNode>\n</BehaviorTree>\n</root>",
            3,
            "needs exactly 2 children",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<dock r="a">\n<AlwaysSuccess/>\n'
            "</dock>\n</BehaviorTree>\n</root>",
            3,
            "needs exactly 0 children",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<SubTree ID="Nope"/>\n</BehaviorTree>\n</root>',
            3,
            "no BehaviorTree with that ID",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<Sequence>\n<SubTree ID="T"/>\n</Sequence>\n'
            "</BehaviorTree>\n</root>",
            4,
            "recursive: T -> T",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<dock r="a" _skipIf="x =="/>\n</BehaviorTree>\n</root>',
            3,
            "_skipIf='x ==': parse error at position 4: expected an operand",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<Script code="a := (1"/>\n</BehaviorTree>\n</root>',
            3,
            "code='a := (1': parse error",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="Root"><dock r="a"/></BehaviorTree>\n</root>',
            2,
            "'Root' is a reserved name",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="dock"><dock r="a"/></BehaviorTree>\n</root>',
            2,
            "must not be the name of a registered node",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="a.b"><dock r="a"/></BehaviorTree>\n</root>',
            2,
            "forbidden character '.'",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="T"><SubTree ID="x:y"/></BehaviorTree>\n'
            '<BehaviorTree ID="x:y"><dock r="a"/></BehaviorTree>\n</root>',
            3,
            "forbidden character ':'",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree><dock r="a"/></BehaviorTree>\n<TreeNodesModel/>\n</root>',
            2,
            "<BehaviorTree> without ID",
        ),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<dock r="a">\n</BehaviorTree>\n</root>',
            4,
            "not well-formed XML: mismatched tag",
        ),
        ('<root BTCPP_format="4">\n<BehaviorTree ID="T"/>\n</root>', 2, "exactly one root node, has 0"),
        ('<root BTCPP_format="4">\n<include path="no/such.xml"/>\n</root>', 2, "cannot read"),
        (
            '<root BTCPP_format="4">\n<BehaviorTree ID="A"><dock r="a"/></BehaviorTree>\n'
            '<BehaviorTree ID="B"><dock r="a"/></BehaviorTree>\n</root>',
            1,
            "no main_tree_to_execute",
        ),
    ],
)
def test_malformed_documents_are_rejected_naming_line(registry, xml, line, message):
    err = _error(xml, registry)
    assert err.line == line
    assert message in str(err)


def test_output_port_literal_is_rejected_naming_line():
    reg = Registry()
    reg.register_action("find", lambda n: SUCCESS, ports=[OutputPort("pose")])
    xml = '<root BTCPP_format="4">\n<BehaviorTree ID="T">\n<find pose="here"/>\n</BehaviorTree>\n</root>'
    err = _error(xml, reg)
    assert err.line == 3 and "needs a {key} reference" in str(err)


SUBTREES = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <SubTree ID="Fetch" item="{wanted}" where="{found_at}" speed="fast"/>
      <SubTree ID="Fetch" name="again" item="box_2" where="{second}"/>
      <SubTree ID="Shared" _autoremap="true"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Fetch">
    <find item="{item}" speed="{speed}" pose="{where}"/>
  </BehaviorTree>
  <BehaviorTree ID="Shared">
    <find item="{wanted}" pose="{shared_out}"/>
  </BehaviorTree>
</root>
"""


class Find(StatefulAction):
    __slots__ = ()
    registration_id = "find"
    ports = (InputPort("item"), InputPort("speed", default="slow"), OutputPort("pose"))

    def on_start(self):
        self.set_output("pose", f"{self.get_input('item')}@{self.get_input('speed')}")
        return SUCCESS


def test_subtree_port_remapping_reads_and_writes_the_parent_blackboard():
    reg = Registry()
    reg.register(Find)
    bb = Blackboard({"wanted": "box_1"})
    tree = load_tree(SUBTREES, reg, blackboard=bb)
    tree.tick()
    assert tree.status is SUCCESS
    assert bb["found_at"] == "box_1@fast"
    assert bb["second"] == "box_2@slow"
    assert bb["shared_out"] == "box_1@slow"
    assert "item" not in bb and "where" not in bb  # subtree keys stay in the subtree
    paths = [n.path for n in tree.nodes()]
    assert "Main/Sequence/Fetch/find" in paths and "Main/Sequence/again/find" in paths


def test_subtrees_round_trip(tmp_path):
    reg = Registry()
    reg.register(Find)
    first = load_tree(SUBTREES, reg)
    text = save_tree(first)
    path = tmp_path / "saved.xml"
    path.write_text(text)
    second = load_tree_file(path, reg)
    assert second.structure() == first.structure()
    assert text.count("<BehaviorTree ID=") == 3


def test_file_errors_name_the_file(tmp_path, registry):
    path = tmp_path / "broken.xml"
    path.write_text(FIG6.replace("<PlanFeasible/>", "<PlanFeasble/>"))
    with pytest.raises(TreeXmlError, match=r"broken\.xml:4: unknown node <PlanFeasble>"):
        load_tree_file(path, registry)
    with pytest.raises(TreeXmlError, match="cannot read"):
        load_tree_file(tmp_path / "missing.xml", registry)


def test_explicit_action_tags_load_and_v3_names_are_refused_with_a_suggestion():
    xml = """<root BTCPP_format="4"><BehaviorTree ID="T">
      <SequenceWithMemory><RetryUntilSuccessful num_attempts="2"><Action ID="AlwaysSuccess"/></RetryUntilSuccessful>
      </SequenceWithMemory></BehaviorTree></root>"""
    tree = load_tree(xml, Registry())
    tree.tick()
    assert tree.status is SUCCESS
    assert [n.id for n in tree.nodes()] == ["SequenceWithMemory", "RetryUntilSuccessful", "AlwaysSuccess"]
    for old, new in (("SequenceStar", "SequenceWithMemory"), ("RetryUntilSuccesful", "RetryUntilSuccessful")):
        with pytest.raises(TreeXmlError, match=f"unknown node <{old}> \\(did you mean '{new}'\\?\\)"):
            load_tree(xml.replace(new, old), Registry())


def test_missing_or_other_format_is_a_warning_and_the_tree_loads():
    for root in ("<root>", '<root BTCPP_format="3">'):
        xml = root + '<BehaviorTree ID="T"><AlwaysSuccess/></BehaviorTree></root>'
        with pytest.warns(TreeXmlWarning, match="BTCPP_format"):
            tree = load_tree(xml, Registry())
        tree.tick()
        assert tree.status is SUCCESS


def test_a_lone_behavior_tree_needs_no_id_and_names_may_hold_slashes_and_uids():
    xml = '<root BTCPP_format="4"><BehaviorTree><Sequence name="a/b" _uid="1"><AlwaysSuccess _uid="2"/></Sequence></BehaviorTree></root>'
    tree = load_tree(xml, Registry())
    tree.tick()
    assert tree.status is SUCCESS
    assert [n.path for n in tree.nodes()] == ["BehaviorTree_0/a%2Fb", "BehaviorTree_0/a%2Fb/AlwaysSuccess"]


def test_include_reads_trees_relative_to_the_including_file(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "inner.xml").write_text(
        '<root BTCPP_format="4"><BehaviorTree ID="Inner"><AlwaysSuccess/></BehaviorTree></root>'
    )
    (tmp_path / "main.xml").write_text(
        '<root BTCPP_format="4" main_tree_to_execute="Main"><include path="sub/inner.xml"/>'
        '<BehaviorTree ID="Main"><SubTree ID="Inner"/></BehaviorTree></root>'
    )
    tree = load_tree_file(tmp_path / "main.xml", Registry())
    tree.tick()
    assert tree.status is SUCCESS and [n.path for n in tree.nodes()] == ["Main/Inner", "Main/Inner/AlwaysSuccess"]


MAIN_LIKE = """<root BTCPP_format="4">
  <BehaviorTree ID="MainTree">
    <RecoveryNode number_of_retries="2" name="GlobalRecovery">
      <RecoveryNode number_of_retries="3" name="Replanning">
        <Sequence>
          <RetryUntilSuccessful num_attempts="3"><AlwaysSuccess name="plan"/></RetryUntilSuccessful>
          <Timeout msec="1500"><AlwaysSuccess name="dispatch"/></Timeout>
          <Parallel success_count="1" failure_count="-1"><AlwaysFailure/><AlwaysSuccess/></Parallel>
          <ReactiveFallback><Inverter><AlwaysSuccess/></Inverter><ForceSuccess><AlwaysFailure/></ForceSuccess>
          </ReactiveFallback>
          <Fallback><ForceFailure><AlwaysSuccess/></ForceFailure><Repeat num_cycles="2"><AlwaysSuccess/></Repeat>
          </Fallback>
        </Sequence>
        <AlwaysSuccess name="replan"/>
      </RecoveryNode>
      <AlwaysFailure name="ars"/>
    </RecoveryNode>
  </BehaviorTree>
</root>"""


def test_every_builtin_loads_saves_and_reloads_identically():
    reg = Registry()
    tree = load_tree(MAIN_LIKE, reg, clock=ManualClock())
    tree.tick()
    assert tree.status is SUCCESS
    text = save_tree(tree)
    again = load_tree(text, reg)
    assert again.structure() == tree.structure()
    assert 'number_of_retries="3"' in text and 'failure_count="-1"' in text and 'msec="1500"' in text
    assert '<Control ID="RecoveryNode">' in text


def test_tree_built_in_python_saves_to_loadable_xml(registry):
    from orchestrator.bt import Parallel, ReactiveSequence, Sequence

    root = ReactiveSequence(
        registry.build("PlanFeasible"),
        Parallel(
            Sequence(registry.build("undock", attrs={"r": "a"})),
            Sequence(registry.build("undock", attrs={"r": "b"})),
            success_count=2,
        ),
    )
    tree = Tree(root, tree_id="PlanManagerTree")
    again = load_tree(save_tree(tree), registry)
    assert again.structure() == tree.structure()


def test_swapping_a_loaded_tree_halts_running_action_once(registry):
    halted = []
    registry.register_action(
        "long_move", lambda n: RUNNING, lambda n: RUNNING, lambda n: halted.append(n.path), ports=[InputPort("r")]
    )
    xml = FIG6.replace('<undock r="idmind"/>', '<long_move r="idmind"/>')
    tree = load_tree(xml, registry)
    tree.tick()
    tree.tick()
    transitions = tree.halt()
    assert halted == ["PlanManagerTree/ReactiveSequence/Sequence/long_move"]
    assert transitions == [
        ("PlanManagerTree/ReactiveSequence/PlanFeasible", "SUCCESS", "IDLE"),
        ("PlanManagerTree/ReactiveSequence/Sequence/long_move", "RUNNING", "IDLE"),
        ("PlanManagerTree/ReactiveSequence/Sequence", "RUNNING", "IDLE"),
        ("PlanManagerTree/ReactiveSequence", "RUNNING", "IDLE"),
    ]
    assert tree.halt() == [] and len(halted) == 1


def test_bare_ampersands_and_less_than_in_attributes_load_as_tinyxml2_reads_them():
    xml = """<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence>
      <Script code="a := 1; b := 2"/>
      <ScriptCondition code="a<2 && b>1"/>
      <AlwaysSuccess _skipIf="a<1 &amp;&amp; b<1"/>
    </Sequence></BehaviorTree></root>"""
    tree = load_tree(xml, Registry())
    tree.tick()
    assert tree.status is SUCCESS
    assert tree.node("T/Sequence/ScriptCondition").attributes() == {"code": "a<2 && b>1"}


def test_a_document_loaded_again_builds_new_nodes_and_validates_again_when_the_registry_changed(registry):
    first, second = load_tree(FIG6, registry), load_tree(FIG6, registry)
    assert not {id(n) for n in first.nodes()} & {id(n) for n in second.nodes()}
    first.tick()
    assert first.status is RUNNING and second.status.name == "IDLE"
    assert [n.path for n in first.nodes()] == [n.path for n in second.nodes()]
    # A registration after the first load can make the same text invalid: it is checked against the registry as it is.
    xml = '<root BTCPP_format="4"><BehaviorTree ID="Later"><AlwaysSuccess/></BehaviorTree></root>'
    load_tree(xml, registry)
    registry.register_action("Later", lambda node: SUCCESS)
    with pytest.raises(TreeXmlError, match="must not be the name of a registered node"):
        load_tree(xml, registry)


def test_a_document_that_warns_warns_at_every_load():
    xml = '<root><BehaviorTree ID="T"><AlwaysSuccess/></BehaviorTree></root>'
    for _ in range(2):
        with pytest.warns(TreeXmlWarning, match="BTCPP_format"):
            load_tree(xml, Registry())
    reg = Registry()
    for _ in range(2):
        with pytest.warns(TreeXmlWarning, match="BTCPP_format"):
            load_tree(xml, reg)


def test_an_included_file_is_read_again_at_every_load(tmp_path):
    inner = tmp_path / "inner.xml"
    inner.write_text('<root BTCPP_format="4"><BehaviorTree ID="Inner"><AlwaysSuccess/></BehaviorTree></root>')
    main = tmp_path / "main.xml"
    main.write_text(
        '<root BTCPP_format="4" main_tree_to_execute="Main"><include path="inner.xml"/>'
        '<BehaviorTree ID="Main"><SubTree ID="Inner"/></BehaviorTree></root>'
    )
    reg = Registry()
    tree = load_tree_file(main, reg)
    tree.tick()
    assert tree.status is SUCCESS
    inner.write_text('<root BTCPP_format="4"><BehaviorTree ID="Inner"><AlwaysFailure/></BehaviorTree></root>')
    tree = load_tree_file(main, reg)
    tree.tick()
    assert tree.status.name == "FAILURE"
