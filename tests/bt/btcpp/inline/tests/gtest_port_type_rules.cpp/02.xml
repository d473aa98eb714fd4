    <root BTCPP_format="4">
      <BehaviorTree>
        <Sequence>
          <NodeWithStringPorts input="hello" output="{value}"/>
          <NodeWithStringPorts input="{value}" output="{result}"/>
        </Sequence>
      </BehaviorTree>
    </root>
  
