    <root BTCPP_format="4">
      <BehaviorTree>
        <Sequence>
          <NodeWithStringPorts input="hello" output="{value}"/>
          <NodeWithGenericPorts input="{value}"/>
        </Sequence>
      </BehaviorTree>
    </root>
  
